# Where one digit meets its feature.
uint8 CONTACT_TIP = 1       # on the fingertip's end
uint8 CONTACT_LATERAL = 2   # on the inside (pad) of the distal segment

string digit                # thumb, finger_1 or finger_2
uint32 patch
geometry_msgs/Point point   # on the surface, planning frame
geometry_msgs/Vector3 normal    # out of the object
uint8 kind
float64 distal_angle        # rad, between the distal link and the contact direction
float64 travel              # m, arc length of the fingertip centre's path
float64 closure_angle       # rad, of the digit's closure variable
geometry_msgs/Point[] path  # fingertip centre, preshape to contact
float64 boundary_distance   # m, from the contact to its patch's boundary, in the face's plane
