# The transform from header.frame_id to child_frame_id.
Header header
string child_frame_id
Transform transform
