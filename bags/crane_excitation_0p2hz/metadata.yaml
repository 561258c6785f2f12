rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    compacted_from: /tmp/tmp.hY3xmHTryT/crane/0.2hz/bag
  duration:
    nanoseconds: 25000000000
  files:
  - duration:
      nanoseconds: 25000000000
    message_count: 50003
    path: crane_excitation_0p2hz.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 50003
  relative_file_paths:
  - crane_excitation_0p2hz.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 25001
    topic_metadata:
      name: /crane_joint_measurement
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
      type: hydraulic_interfaces/msg/CraneJointMeasurement
      type_description_hash: 
        RIHS01_014ca0832e380b9786e62f63b41d00ddf9e68f0d9e3561343bb4fcaecdf4bc2b
  - message_count: 25002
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
  version: 9
