<?xml version="1.0" encoding="UTF-8"?>
<!-- SROS2 access-control policy of the HDD servo loop (schema: sros2 policy 0.2.0). One enclave per process:
     only /hdd/controller may publish hdd/command, only /hdd/plant may publish hdd/measurement, the recorder only
     subscribes. Anything not allowed here is denied (sros2 generates default-DENY permissions).
     Generate the signed permissions of each enclave with `ros2 security create_permission` (docs/security.md). -->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/hdd/plant">
      <profiles>
        <profile ns="/" node="hdd_plant">
          <topics publish="ALLOW">
            <topic>hdd/measurement</topic>
            <topic>hdd/plant_state</topic>
            <topic>hdd/fault</topic>
            <topic>clock</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>hdd/command</topic>
          </topics>
          <topics publish="DENY">
            <topic>hdd/command</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/hdd/controller">
      <profiles>
        <profile ns="/" node="hdd_controller">
          <topics publish="ALLOW">
            <topic>hdd/command</topic>
            <topic>hdd/controller_state</topic>
            <topic>hdd/fault</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>hdd/measurement</topic>
          </topics>
          <topics publish="DENY">
            <topic>hdd/measurement</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/hdd/recorder">
      <profiles>
        <profile ns="/" node="rosbag2_recorder">
          <topics subscribe="ALLOW">
            <topic>hdd/measurement</topic>
            <topic>hdd/command</topic>
            <topic>hdd/plant_state</topic>
            <topic>hdd/controller_state</topic>
            <topic>hdd/fault</topic>
            <topic>clock</topic>
            <topic>parameter_events</topic>
            <topic>rosout</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics publish="DENY">
            <topic>hdd/command</topic>
            <topic>hdd/measurement</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Who may tune the running loop (ros2 param): only processes started with this enclave. -->
    <enclave path="/hdd/operator">
      <profiles>
        <profile ns="/" node="operator">
          <services request="ALLOW">
            <service>/hdd_plant/describe_parameters</service>
            <service>/hdd_plant/get_parameter_types</service>
            <service>/hdd_plant/get_parameters</service>
            <service>/hdd_plant/list_parameters</service>
            <service>/hdd_plant/set_parameters</service>
            <service>/hdd_plant/set_parameters_atomically</service>
            <service>/hdd_controller/describe_parameters</service>
            <service>/hdd_controller/get_parameter_types</service>
            <service>/hdd_controller/get_parameters</service>
            <service>/hdd_controller/list_parameters</service>
            <service>/hdd_controller/set_parameters</service>
            <service>/hdd_controller/set_parameters_atomically</service>
          </services>
          <topics publish="ALLOW">
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
