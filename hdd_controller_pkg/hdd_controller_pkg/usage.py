"""`--help` of the controller node's executables (ROS-free): generated from parameters.py and the topics."""
from __future__ import annotations

from hdd_common import topics
from hdd_common.loop_supervision import FAULT_TOPIC
from hdd_common.node_cli import NodeUsage, TopicUse

from hdd_controller_pkg import parameters


def usage(executable: str, controller_type: str | None) -> NodeUsage:
    """`--help` of `ros2 run hdd_controller_pkg <executable>`, generated from parameters.py."""
    preset = (f"controller_type is preset to {controller_type} (a -p controller_type:=... still wins)."
              if controller_type else "The law comes from the controller_type parameter (default rise_nn).")
    program = f"ros2 run hdd_controller_pkg {executable}"
    return NodeUsage(
        program=program, node_name="hdd_controller",
        summary="HDD servo controller: answers each measurement y_k with the saturated VCM command u_k, in "
                "lock-step with the plant. A managed (lifecycle) node that outlives plant runs: each new plant's run is "
                "answered from the law's initial state, as by a freshly started controller. " + preset,
        parameter_groups=(("control-law parameters", parameters.PARAMETERS),
                          ("node parameters", parameters.NODE_PARAMETERS)),
        topics=(TopicUse("sub", topics.MEASUREMENT, "hdd_interfaces/msg/Measurement", "y_k from the plant"),
                TopicUse("pub", topics.COMMAND, "hdd_interfaces/msg/VcmCommand", "u_k answering sample k"),
                TopicUse("pub", topics.CONTROLLER_STATE, "hdd_interfaces/msg/ControllerState",
                         "reference, errors, NN output (recorded)"),
                TopicUse("pub", FAULT_TOPIC, "hdd_interfaces/msg/FaultEvent", "faults (transient local)")),
        exit_codes=((0, "stopped by SIGINT/SIGTERM, or by the lifecycle transition shutdown"),
                    (2, "bad argument or parameter, sample_time mismatch with the plant, or no recorder "
                        "(wait_for_recorder)")),
        notes=("Lifecycle (autostart:=false, `ros2 lifecycle set /hdd_controller configure`): docs/lifecycle.md.",),
        examples=(f"{program}", f"{program} --ros-args -p pd.kp:=3e7 -p u_max:=2.5",
                  f"{program} --ros-args --params-file hdd_tools/config/step.yaml"))
