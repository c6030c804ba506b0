<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile for the rig's nodes: UDPv4 on the loopback interface as the
     only transport (no shared memory), discovery by unicast to this machine's ports. ros2_ws/run_graph.sh --dds-profile
     ros2_ws/config/dds/udp_loopback.xml; measured against the defaults in docs/graph.md. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>rig_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <!-- the initial peers are the local ports of this many participants: the graph has
           six and a probe -->
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="rig_udp_loopback" is_default_profile="true">
    <rtps>
      <builtin>
        <!-- a unicast discovery locator: no multicast group is joined (the port: Fast DDS's
             well-known one for the domain) -->
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>rig_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
