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
</profiles>
