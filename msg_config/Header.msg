# std_msgs/msg/Header (mirrored by src/node/messages.rs)
builtin_interfaces/Time stamp
string frame_id
