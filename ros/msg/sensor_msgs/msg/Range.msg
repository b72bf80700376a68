# A single range reading from an active ranger (sonar, infrared) that emits a cone.
uint8 ULTRASOUND=0
uint8 INFRARED=1

Header header
uint8 radiation_type
float32 field_of_view
float32 min_range
float32 max_range
float32 range
