# A segmented surface patch in the planning frame.
uint8 TYPE_PLANE = 0
uint8 TYPE_CYLINDER = 1
uint8 TYPE_SPHERE = 2
uint8 TYPE_QUADRIC = 3

uint32 id
uint32 view
uint8 type
float64[] parameters        # plane: nx ny nz d (n.p = d); quadric: the 10 coefficients of
                            # a x2 + b y2 + c z2 + d xy + e yz + f zx + g x + h y + i z + j = 0
float64 radius              # cylinder or sphere radius, or the smallest radius of curvature
bool convex
geometry_msgs/Vector3 normal    # outward (towards the sensor), at the centroid
geometry_msgs/Point centroid
float64 area                # m^2
geometry_msgs/Point[] boundary  # ordered polygon
uint32 point_count
float64 fit_rms             # m
bool support                # the table
bool inferred               # not measured: a box's side no view saw (objects.hidden_faces); no points
bool wall                   # an upright plane on the support, larger than an object's face: no part of the hand passes it
uint32 object               # its SceneObject's id (0: the support, or on no object)
bool graspable
string feature_verdict      # why it is or is not a graspable feature
