<?xml version="1.0" encoding="UTF-8"?>
<!--
  Same-host profile: shared memory with a large segment. The default 512 KiB segment is too
  small for bursts of ~100 KB requests and Fast DDS has no fallback (FASTDDS.md), so this
  profile uses 16 MiB. Discovery still runs over UDP on loopback.
  Use: FASTRTPS_DEFAULT_PROFILES_FILE=deploy/fastdds/same_host.xml adpro-server ...
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>adpro_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>adpro_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="adpro_same_host" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>adpro_shm</transport_id>
          <transport_id>adpro_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
