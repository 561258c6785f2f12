rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    recorder_counts: '{"/force_controller/status": {"received": 4004, "written": 4004},
      "/valve_command": {"received": 4002, "written": 4002}, "/actuator_state": {"received":
      4001, "written": 4001}, "/plant_status": {"received": 41, "written": 41}}'
  duration:
    nanoseconds: 4000000000
  files:
  - duration:
      nanoseconds: 4000000000
    message_count: 12048
    path: bag.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 12048
  relative_file_paths:
  - bag.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 4004
    topic_metadata:
      name: /force_controller/status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: hydraulic_interfaces/msg/ControllerStatus
      type_description_hash: 
        RIHS01_2aa3dd586a27410ec2e75392e106cd704bee53a5a4c3aeeddc87262a7a9cd748
  - message_count: 4002
    topic_metadata:
      name: /valve_command
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: hydraulic_interfaces/msg/ValveCommand
      type_description_hash: 
        RIHS01_ddefb350e7690c3ca2fe1dfda701edd24fb72282e91bcdda0ca140a23ccb0b67
  - message_count: 4001
    topic_metadata:
      name: /actuator_state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: hydraulic_interfaces/msg/ActuatorState
      type_description_hash: 
        RIHS01_2e1449c8d03a0eb9451add9b5340c3f4c8adeb16f1ddfade9787b195a4b65fda
  - message_count: 41
    topic_metadata:
      name: /plant_status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: hydraulic_interfaces/msg/PlantStatus
      type_description_hash: 
        RIHS01_51b6b59e9bc2e69a27181e68d8486e93d72c1a6c17c00c19a36c01f6ab83c4b3
  version: 9
