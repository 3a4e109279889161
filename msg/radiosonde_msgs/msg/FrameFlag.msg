# A flagger's verdict on one frame (what `sondetwin score` reads from an MCAP topic).
std_msgs/Header header
uint32 frame_number   # RS41 frame counter of the frame judged
bool flagged          # true: the flagger distrusts this frame's measurements
