# A robot switched the model it decides a worker with, on <ns>/swarm/mode.

# stamp: the camera frame's slot of the first decision in the new mode; frame_id: robot id.
std_msgs/Header header
uint32 worker_id
uint64 frame
# "" on the worker's first decision, else "ego" or "collective-<n>".
string from_mode
string to_mode
# The robots whose votes made the decision in the new mode.
string[] robots
