<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile for the rig's nodes: shared memory as the only transport
     (discovery included), so no socket is opened and DDS stays on this machine by
     construction. ros2_ws/run_graph.sh --dds-profile ros2_ws/config/dds/shm_only.xml;
     measured against the defaults in docs/graph.md. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>rig_shm</transport_id>
      <type>SHM</type>
      <!-- a vehicle period's /plant/samples (200 periods x 36 fields x 8 B = 58 kB) and a
           few in flight per reader -->
      <segment_size>4194304</segment_size>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="rig_shm_only" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>rig_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
