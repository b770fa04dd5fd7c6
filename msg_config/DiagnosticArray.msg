# diagnostic_msgs/msg/DiagnosticArray (mirrored by src/node/messages.rs)
std_msgs/Header header
diagnostic_msgs/DiagnosticStatus[] status
