# A pose with its 6x6 covariance (x, y, z, rotation about x, y, z), row-major.
Pose pose
float64[36] covariance
