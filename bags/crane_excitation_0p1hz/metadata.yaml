rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: file
  custom_data: null
  duration:
    nanoseconds: 50000000000
  files:
  - duration:
      nanoseconds: 50000000000
    message_count: 100003
    path: crane_excitation_0p1hz.mcap.zstd
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 100003
  relative_file_paths:
  - crane_excitation_0p1hz.mcap.zstd
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 50001
    topic_metadata:
      name: /crane_joint_measurement
      offered_qos_profiles: []
      serialization_format: cdr
      type: hydraulic_interfaces/msg/CraneJointMeasurement
      type_description_hash: 
        RIHS01_a4a864788ef76c2d2422351f738854eef18490568eee6f15aa0fe7aa91f54ee5
  - message_count: 50002
    topic_metadata:
      name: /valve_command
      offered_qos_profiles: []
      serialization_format: cdr
      type: hydraulic_interfaces/msg/ValveCommand
      type_description_hash: 
        RIHS01_ddefb350e7690c3ca2fe1dfda701edd24fb72282e91bcdda0ca140a23ccb0b67
  version: 9
