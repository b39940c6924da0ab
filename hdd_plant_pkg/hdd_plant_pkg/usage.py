"""`--help` of the plant node (ROS-free): generated from parameters.py, the topics and the exit codes."""
from __future__ import annotations

from hdd_common import topics
from hdd_common.loop_supervision import (EXIT_FAULT_COMPLETE, EXIT_FAULT_STOP, EXIT_NO_PEER, EXIT_USAGE,
                                         FAULT_TOPIC)
from hdd_common.node_cli import NodeUsage, TopicUse

from hdd_plant_pkg import parameters


def usage() -> NodeUsage:
    """`--help` of `ros2 run hdd_plant_pkg plant`, generated from parameters.py."""
    program = "ros2 run hdd_plant_pkg plant"
    return NodeUsage(
        program=program, node_name="hdd_plant",
        summary="HDD voice-coil-motor plant (LuGre friction, disturbances, noise). It owns simulated time: per "
                "sample it publishes /clock and y_k, waits for the command answering k, advances the model, "
                "and exits after num_samples samples.",
        parameter_groups=(("plant parameters", parameters.PARAMETERS),
                          ("node parameters", parameters.NODE_PARAMETERS)),
        topics=(TopicUse("pub", topics.CLOCK, "rosgraph_msgs/msg/Clock", "simulated time t_k = k Te"),
                TopicUse("pub", topics.MEASUREMENT, "hdd_interfaces/msg/Measurement", "y_k for the controller"),
                TopicUse("pub", topics.PLANT_STATE, "hdd_interfaces/msg/PlantState", "true state (recorded)"),
                TopicUse("sub", topics.COMMAND, "hdd_interfaces/msg/VcmCommand", "u_k from the controller"),
                TopicUse("pub", FAULT_TOPIC, "hdd_interfaces/msg/FaultEvent", "faults (transient local)")),
        exit_codes=((0, "every sample run, or stopped by SIGINT/SIGTERM (or the lifecycle transition shutdown)"),
                    (EXIT_USAGE, "bad argument or parameter, or sample_time mismatch with the controller"),
                    (EXIT_NO_PEER, "no controller (or recorder) within startup_timeout, also after the controller "
                                   "left the graph mid-run"),
                    (EXIT_FAULT_STOP, "stopped by a fault (safe action stop, or no controller within "
                                      "fault.recovery_timeout)"),
                    (EXIT_FAULT_COMPLETE, "every sample run, but faults happened (safe commands applied)")),
        notes=("Faults and safe actions: docs/faults.md. A controller stopped cleanly (Ctrl-C) leaves the graph: the "
               "plant pauses simulated time at its sample and waits up to startup_timeout for a new controller, "
               "which resumes the run (docs/lifecycle.md).",
               "Lifecycle (autostart:=false, `ros2 lifecycle set /hdd_plant configure`): docs/lifecycle.md."),
        examples=(f"{program} --ros-args -p num_samples:=2000",
                  f"{program} --ros-args --params-file hdd_tools/config/step.yaml"))
