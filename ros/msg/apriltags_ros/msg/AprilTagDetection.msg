# One tag seen by the camera: its id, its side in metres, its pose in the camera frame.
int32 id
float64 size
geometry_msgs/PoseStamped pose
