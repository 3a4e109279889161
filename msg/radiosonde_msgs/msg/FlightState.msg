# Ground truth of the simulated flight. Positions in a local frame with its origin at the
# launch point: x east, y north, z up (m); velocities m/s, accelerations m/s^2.
std_msgs/Header header
geometry_msgs/Pose ball_pose
geometry_msgs/Vector3 ball_velocity_mps
geometry_msgs/Vector3 ball_acceleration_mps2
geometry_msgs/Pose radio_pose
geometry_msgs/Vector3 radio_velocity_mps
geometry_msgs/Vector3 radio_acceleration_mps2
geometry_msgs/Vector3 radio_specific_force_mps2  # what an accelerometer on the radio reads
geometry_msgs/Point[] string_node_positions_m    # from the ball end to the radio end
float64[] string_tensions_n                      # one per string element, ball end first
float64 string_length_m                          # deployed length
float64 balloon_diameter_m
float64 air_density_kgpm3                        # at the ball
geometry_msgs/Vector3 wind_at_ball_mps
StationLink[] link                               # each ground station's link budget now
