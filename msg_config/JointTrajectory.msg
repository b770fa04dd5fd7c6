# trajectory_msgs/msg/JointTrajectory (mirrored by src/node/messages.rs)
std_msgs/Header header
string[] joint_names
trajectory_msgs/JointTrajectoryPoint[] points
