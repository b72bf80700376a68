# A camera's calibration: size, distortion model and coefficients, intrinsic K,
# rectification R and projection P, binning and region of interest.
Header header
uint32 height
uint32 width
string distortion_model
float64[] D
float64[9] K
float64[9] R
float64[12] P
uint32 binning_x
uint32 binning_y
RegionOfInterest roi
