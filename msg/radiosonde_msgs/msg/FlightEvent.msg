# Something that happened during the flight.
uint8 LAUNCH = 0
uint8 STRING_DEPLOYED = 1
uint8 ACCEL_LIMIT_EXCEEDED = 2
uint8 ACCEL_LIMIT_CLEARED = 3
uint8 BURST = 4
uint8 WIND_REJECTED = 5
uint8 SHUTDOWN = 6
uint8 PARACHUTE_OPEN = 7
uint8 LANDED = 8
uint8 LINE_BREAK = 9
std_msgs/Header header
uint8 kind                         # one of the constants above
float64 peak_acceleration_mps2     # for the acceleration events; NaN when not applicable
string detail                      # human-readable detail, e.g. the reason a wind field was rejected
