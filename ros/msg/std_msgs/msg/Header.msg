# Standard metadata for stamped data: a sequence number, a time and a frame.
uint32 seq
time stamp
string frame_id
