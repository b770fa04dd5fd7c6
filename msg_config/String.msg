# std_msgs/msg/String (mirrored by src/node/messages.rs)
string data
