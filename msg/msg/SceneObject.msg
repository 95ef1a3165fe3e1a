# An object on the support: the measured patches above it, grouped by 3-D adjacency
# (objects.separation). SI units, planning frame.
uint32 id                               # 1, 2, ... by measured points, most first
uint32[] patches                        # its surface patches' ids
geometry_msgs/Point centroid            # the mean of its measured points
geometry_msgs/Pose bounding_box_pose    # the box's centre; z along the support's normal,
                                        # x along the longer side of the least-area rectangle around the points seen from above
geometry_msgs/Vector3 bounding_box_size # edge lengths along the box's axes (m), down to the support
uint32 point_count                      # measured points above the support
bool planned                            # picked by objects.selection
