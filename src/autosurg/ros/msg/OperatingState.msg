# crtk_msgs/OperatingState (CRTK 1.x): the robot's operating state, sent on change.
# state: DISABLED, ENABLED, PAUSED or FAULT; is_homed: every joint homed;
# is_busy: a move_* trajectory (or the homing) is under way.
std_msgs/Header header
string state
bool is_homed
bool is_busy
