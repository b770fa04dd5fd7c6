# diagnostic_msgs/msg/KeyValue (mirrored by src/node/messages.rs)
string key
string value
