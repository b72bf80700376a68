# An uncompressed image; (0,0) is the top-left corner.
Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
