<?xml version="1.0" encoding="UTF-8"?>
<!--
  The integration tests' profile: UDP on loopback only (a process killed with SIGKILL leaves
  no shared-memory files behind, and no test traffic leaves the machine), and a short
  participant lease so that a crashed peer is noticed in seconds rather than 20 s.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>adpro_test_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="adpro_test">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>3</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>adpro_test_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- Fast DDS's default 20 s lease: a client killed with SIGKILL stays matched (and never
         acknowledges) for that long, as real robots' controllers do. -->
    <participant profile_name="adpro_test_long_lease">
      <rtps>
        <userTransports>
          <transport_id>adpro_test_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
