<?xml version="1.0" encoding="UTF-8"?>
<!-- ipb's multi-machine Fast DDS profile: UDPv4 on the listed interfaces only, unicast discovery.

     Use it on every machine of the graph (bench PC with the DAQ bridge, controller PC, camera
     PC, analysis PC):  IPB_DDS_PROFILE=/path/to/this/file ipb run ...  (ipb_msgs.dds passes it
     to Fast DDS as FASTRTPS_DEFAULT_PROFILES_FILE).  Edit the addresses: interfaceWhiteList
     holds the address of every machine's bench-network interface (each machine uses the ones it
     has and ignores the rest), initialPeersList the same addresses (discovery is unicast, no
     multicast needed).  No shared-memory transport: every sample goes over the listed network,
     so a cable fault is a fault (and processes on one machine still talk through its address).
     The shipped addresses are the ones tests/test_multimachine_netns_ros.py gives its three
     network namespaces (198.18.0.0/15, reserved for network benchmarking, RFC 2544).
     The default profile (fastdds_loopback.xml) stays loopback-only. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>ipb_udp_bench_network</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>198.18.0.1</address>
        <address>198.18.0.2</address>
        <address>198.18.0.3</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="ipb_multimachine" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>ipb_udp_bench_network</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <initialPeersList>
          <locator><udpv4><address>198.18.0.1</address></udpv4></locator>
          <locator><udpv4><address>198.18.0.2</address></udpv4></locator>
          <locator><udpv4><address>198.18.0.3</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
