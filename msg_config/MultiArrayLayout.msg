# std_msgs/msg/MultiArrayLayout (mirrored by src/node/messages.rs)
std_msgs/MultiArrayDimension[] dim
uint32 data_offset
