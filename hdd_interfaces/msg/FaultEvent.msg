# A fault seen by a loop node and what it did about it, published on /hdd/fault (reliable, transient local).
builtin_interfaces/Time stamp   # simulated time t_k of the sample concerned
uint64 sample                   # sample index k concerned
string node                     # reporting node: "hdd_plant" or "hdd_controller"
string kind                     # command_timeout, bad_command, controller_resumed, bad_measurement, plant_gone,
                                # several_publishers, second_publisher, publisher_replaced, publisher_trusted
string action                   # what was done: hold, zero, stop, resume, exit, accept, refuse
string detail                   # one human-readable line
uint64 ignored                  # messages ignored so far by this node (stale, duplicated, out of order)
uint64 refused                  # messages refused so far by this node (non-finite or out of range)
string[] publishers             # publisher faults: "<namespace>/<node> gid=<GID>" of each one, the trusted first
