<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>ipb_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <!-- Without multicast (none on lo) discovery is unicast to the initial peer 127.0.0.1 at the
           ports of participant IDs 0..maxInitialPeersRange-1 (Fast DDS default 4): two participants
           both with ID >= 4 (the 5th and 6th process of a graph) never found each other. -->
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>ipb_shm</transport_id>
      <type>SHM</type>
      <!-- 16 MiB: a 1280x720 RGB camera frame (2.7 MB) fits one segment; the 512 KiB
           default pushes frames onto fragmented UDP and most are lost. -->
      <segment_size>16777216</segment_size>
      <!-- 8192 descriptors per receiving port: the 512 default overflowed when a recorder at
           normal priority was starved for a few hundred ms beside 1 kHz sources (a HIL run under
           stress-ng lost 1648 JointStates in 196 gaps, docs/results.md "Recorder at the stop"). -->
      <port_queue_capacity>8192</port_queue_capacity>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="ipb_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>ipb_udp_loopback</transport_id>
        <transport_id>ipb_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
  <!-- The motor command (reliable, depth 1, 500-1000 per second; rmw_fastrtps applies the data_writer
       profile named like the ROS topic).  Fast DDS's defaults cost the controller two wake-ups of its
       event thread per command: a reliable writer restarts its NACK-suppression timer for every sample
       to every reader in another process (0 s: it fires at once), and with a depth-1 history every
       sample carries a piggyback heartbeat that each reader answers with an ACKNACK (a wake-up of the
       writer's receive thread every few samples).  Suppressing NACKs for 20 ms and heartbeating only
       periodically (default period, 3 s) took those from 1.4 and 0.18 per command to 0.1 and 0
       (docs/results.md, "Controller cycle at 1 kHz"); a lost command is still NACKed and resent, but
       with depth 1 a newer one has replaced it long before. -->
  <data_writer profile_name="/ipb/motor/voltage">
    <qos>
      <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
    </qos>
    <times>
      <nackSupressionDuration><sec>0</sec><nanosec>20000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
