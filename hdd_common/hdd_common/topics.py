"""Topic names and the lock-step QoS settings shared by the plant, controller, recorder and tests."""

MEASUREMENT = "/hdd/measurement"
COMMAND = "/hdd/command"
PLANT_STATE = "/hdd/plant_state"
CONTROLLER_STATE = "/hdd/controller_state"
CLOCK = "/clock"

# Reliable, volatile, keep-last: lock-step has at most one message in flight per topic, the recorder asks for more.
LOCKSTEP_DEPTH = 10
RECORDER_DEPTH = 10000
