# One robot's consensus on the station a worker is heading to: a swarm decision
# (swarm/<fleet>/robot/<robot>/decision/<human>) as a ROS 2 message on <ns>/swarm/intent.

# stamp: the decided camera frame's slot (frame / rate); frame_id: the publishing robot's id.
std_msgs/Header header
# The fleet-wide worker id the robots agree on.
uint32 worker_id
# The swarm's frame index of the decided camera frame.
uint64 frame
# 0 storage area, 1 workstation, 2 assembly station, 3 manufacturing station.
uint8 predicted_station
# Share of the consensus weight on predicted_station, in [0, 1].
float32 confidence
# The publishing robot's active model: "ego" or "collective-<n>".
string mode
# The robots whose votes made this decision.
string[] robots
# The consensus weight of each station, normalised to sum 1 (4 entries).
float32[] station_probabilities
