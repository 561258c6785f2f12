rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 4000000000
  files:
  - duration:
      nanoseconds: 4000000000
    message_count: 12045
    path: bag.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 12045
  relative_file_paths:
  - bag.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 4001
    topic_metadata:
      name: /actuator_state
      offered_qos_profiles: []
      serialization_format: cdr
      type: hydraulic_interfaces/msg/ActuatorState
      type_description_hash: 
        RIHS01_cf7111d08dbd20422d74b6a7988f68fdefc38c46ac233b2693bacf437ba456df
  - message_count: 41
    topic_metadata:
      name: /plant_status
      offered_qos_profiles: []
      serialization_format: cdr
      type: hydraulic_interfaces/msg/PlantStatus
      type_description_hash: 
        RIHS01_3030aeb23497b39610f17df3f8b58512249eb4caf6a4a92d206d7bb13d3bd295
  - message_count: 4002
    topic_metadata:
      name: /valve_command
      offered_qos_profiles: []
      serialization_format: cdr
      type: hydraulic_interfaces/msg/ValveCommand
      type_description_hash: 
        RIHS01_ddefb350e7690c3ca2fe1dfda701edd24fb72282e91bcdda0ca140a23ccb0b67
  - message_count: 4001
    topic_metadata:
      name: /force_controller/status
      offered_qos_profiles: []
      serialization_format: cdr
      type: hydraulic_interfaces/msg/ControllerStatus
      type_description_hash: 
        RIHS01_3af5ca5ca76eb1e8d31f11eed20984d27ccdfa9ea9c29dbc76ccd577b40dd741
  version: 9
