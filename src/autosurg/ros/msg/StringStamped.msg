# crtk_msgs/StringStamped (CRTK 1.x): a time-stamped string; the dVRK's state_command takes
# one of enable, disable, home, unhome, pause, resume.
std_msgs/Header header
string string
