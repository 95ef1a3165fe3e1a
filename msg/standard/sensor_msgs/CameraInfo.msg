# This message defines meta information for a camera (calibration, intrinsics, rectification,
# projection, binning, region of interest).

std_msgs/Header header # Header timestamp should be acquisition time of image
                             # Header frame_id should be optical frame of camera

uint32 height
uint32 width

# The distortion model used. Supported models are listed in
# sensor_msgs/distortion_models.hpp.
string distortion_model

# The distortion parameters, size depending on the distortion model.
float64[] d

# Intrinsic camera matrix for the raw (distorted) images: [fx 0 cx; 0 fy cy; 0 0 1].
float64[9]  k

# Rectification matrix (stereo cameras only).
float64[9]  r

# Projection/camera matrix of the rectified image: [fx' 0 cx' Tx; 0 fy' cy' Ty; 0 0 1 0].
float64[12] p

# Binning: 0 and 1 both mean no subsampling.
uint32 binning_x
uint32 binning_y

# Region of interest (all zeros or the full resolution: the full image).
RegionOfInterest roi
