# Default parameters of loopdyn_node, in the ROS 2 parameter-file format:
#   loopdyn_node --ros-args --params-file msg_config/loopdyn.yaml
/**:
  ros__parameters:
    # The robot: a URDF file (relative paths from the working directory), or its text. With both empty the
    # node subscribes to the robot_description topic (std_msgs/String, transient local).
    urdf_path: urdf/five_link.urdf
    robot_description: ""
    # An SDF model's open choices (as loopdyn's --fixed-base, --actuated, --lock, --cut), e.g. Cassie:
    #   fixed_base: true
    #   actuated_joints: [left-roll-op, left-yaw-op, ...]
    #   locked_joints: [left-knee-shin-joint, right-knee-shin-joint]
    #   cut_joints: [...]
    gravity: [0.0, 0.0, -9.81]
    # Torque-sensitivity topics ~/torque_sensitivity/<owner>/<kind>; link/joint names as in the URDF.
    sensitivity_parameters: [link1/mass, link2/mass, link3/mass, link4/mass, link5/mass]
    # backward (no lag) | central (one sample of lag, second order) | zero
    acceleration_source: backward
    # best_effort matches reliable and best-effort publishers; reliable only reliable ones.
    joint_states_reliability: best_effort
    joint_states_depth: 100
    publish_tree_joint_states: true
    # Integrate σ = ∂q_a/∂p (eq. 13) along the stream: ~/trajectory_sensitivity/<owner>/<kind>.
    trajectory_sensitivity: false
    # Rolling RMS of the torque residual (measured effort − τ_c) on /diagnostics, over this many samples;
    # above residual_rms_warn (N·m, 0 = off) for a joint, /diagnostics is a WARN.
    residual_window: 1000
    residual_rms_warn: 0.0
    use_sim_time: false
