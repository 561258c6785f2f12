<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the hydraulic control packages: DDS on the loopback interface only, over
  UDPv4, with no shared-memory transport.

  Why: Fast DDS 2.14's shared-memory transport guards each port with interprocess mutexes
  (lock timeout compiled in at 1000 ms) and re-opens a dead reader's port with a health check
  of up to 1000 ms, in the publishing thread; a reader killed at the wrong moment then stalls
  every writer of the host for up to a second (docs/safety.md). UDP on loopback has no such
  shared state between processes.

  Use it with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps takes the
  participant settings from this profile as they are (with LOCALHOST it switches the built-in
  transports off and adds a shared-memory transport of its own), and
  FASTRTPS_DEFAULT_PROFILES_FILE=<this file>. scripts/env.sh sets both.

  What keeps it on loopback: the only transport is UDPv4 with 127.0.0.1 as its one allowed
  interface; the locators on which participants listen are unicast 127.0.0.1 (giving them
  prevents the default multicast locator); peers are found by unicast announcements to
  127.0.0.1 at the ports of participant ids 0..maxInitialPeersRange-1.

  Threads: a process that runs the loop under SCHED_FIFO (HYDRAULIC_REALTIME_PRIORITY) would
  pass that policy on to every thread Fast DDS starts. Here the sender thread of the built-in
  flow controllers (dds.asyn: resends to readers that lost samples, history for late joiners)
  and the timed-events thread (dds.ev: heartbeats) are at normal priority: at the loop's
  priority, resends to a reader that fell behind took the CPU for minutes. Under SCHED_FIFO P
  the node runtime loads a copy with both at P - 10 instead
  (hydraulic_common.core.dds_transport.realtime_profile): at normal priority the loop's
  publish() waited for one of them preempted while it held a writer's lock (docs/safety.md);
  HYDRAULIC_DDS_SERVICE_THREADS=normal keeps this file's normal priority.
  The reception threads (dds.udp) keep the process's policy: they deliver
  the loop's commands.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hydraulic_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- as many processes per domain as rmw_fastrtps's LOCALHOST mode finds (32) -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <!-- a full socket buffer drops the datagram (reliable writers resend) instead of
             blocking the publishing thread -->
        <non_blocking_send>true</non_blocking_send>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hydraulic_loopback_participant" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>hydraulic_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <!-- scheduling_policy 0: SCHED_OTHER; no priority given: the nice value is kept -->
        <builtin_controllers_sender_thread>
          <scheduling_policy>0</scheduling_policy>
        </builtin_controllers_sender_thread>
        <timed_events_thread>
          <scheduling_policy>0</scheduling_policy>
        </timed_events_thread>
      </rtps>
    </participant>
  </profiles>
</dds>
