"""Topic names and the lock-step QoS settings shared by the plant, controller, recorder and tests."""

MEASUREMENT = "/hdd/measurement"
COMMAND = "/hdd/command"
PLANT_STATE = "/hdd/plant_state"
CONTROLLER_STATE = "/hdd/controller_state"
CLOCK = "/clock"
FAULT = "/hdd/fault"  # hdd_interfaces/msg/FaultEvent, from the plant and the controller (docs/faults.md)
# One message per sample on each of these (and on /clock).
LOOP_TOPICS = (MEASUREMENT, COMMAND, PLANT_STATE, CONTROLLER_STATE)

# Reliable, volatile, keep-last. Lock-step has one message in flight towards its peer, but the recorder may lag
# the loop: a reliable writer drops what falls out of its history, so the history is deep on both sides.
LOCKSTEP_DEPTH = 10000
RECORDER_DEPTH = 10000
