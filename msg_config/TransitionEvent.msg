# lifecycle_msgs/msg/TransitionEvent (mirrored by src/node/messages.rs)
uint64 timestamp
lifecycle_msgs/Transition transition
lifecycle_msgs/State start_state
lifecycle_msgs/State goal_state
