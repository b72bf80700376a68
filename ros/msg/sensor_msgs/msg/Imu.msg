# An inertial measurement: orientation, angular velocity and linear acceleration, each with
# its row-major 3x3 covariance (-1 in the first element: not given).
Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance

geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
