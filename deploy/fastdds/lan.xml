<?xml version="1.0" encoding="UTF-8"?>
<!--
  LAN profile: robots on other hosts. UDPv4 only (shared memory carries nothing across
  hosts), with 4 MiB socket buffers for bursts of ~65-100 KB requests; the kernel caps them
  at net.core.rmem_max / wmem_max, so raise those to match (FASTDDS.md):
    sysctl -w net.core.rmem_max=4194304 net.core.wmem_max=4194304
  Use: adpro-server with dds.profiles_file: fastdds/lan.xml, participant_profile: adpro_lan.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>adpro_lan_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="adpro_lan">
      <rtps>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <userTransports>
          <transport_id>adpro_lan_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- The same with DDS Security (docs/security.md). -->
    <participant profile_name="adpro_lan_secure">
      <rtps>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <userTransports>
          <transport_id>adpro_lan_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <!-- The built-in plugins; each participant's files (identity, permissions) come from
             dds.security in the server's YAML, or the tools' security option
             (docs/security.md). Security turns data-sharing off, and RTPS messages are
             protected one by one. -->
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
    <!-- Discovery Server (docs/fleet.md): for large fleets and networks without multicast,
         every participant is a discovery CLIENT of one Fast DDS Discovery Server and learns
         the others from it instead of announcing itself to all; data still flows directly,
         over the UDP transport above. Start the server where every participant reaches it,
         and put its address here (127.0.0.1:11811 serves one host):
           fastdds discovery -i 0 -l 0.0.0.0 -p 11811
         The prefix is the one `fastdds discovery -i 0` takes (server id 0). Use
         participant_profile: adpro_discovery_client (server YAML) or --profile
         adpro_discovery_client (tools) with this file. -->
    <participant profile_name="adpro_discovery_client">
      <rtps>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>127.0.0.1</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>adpro_lan_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- The topics' QoS (read by adpro's server and client; FASTDDS.md: what worked). -->
    <data_writer profile_name="adpro_request_reply_writer">
      <!-- KEEP_ALL within bounds: KEEP_LAST would replace unacknowledged samples in a burst. -->
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>256</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <!-- A lost fragment is repaired after the next heartbeat (default 3 s). -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_writer profile_name="adpro_reply_writer">
      <!-- KEEP_LAST 1024: one reply writer serves every client, and a reader that is gone but
           not yet unmatched never acknowledges; under KEEP_ALL it would block the replies to
           live clients (service_entities.h, ReplyWriterQos). -->
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <!-- A lost fragment is repaired after the next heartbeat (default 3 s). -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_reader profile_name="adpro_request_reply_reader">
      <!-- KEEP_ALL within bounds: KEEP_LAST would replace unacknowledged samples in a burst. -->
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>256</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>
    <!-- Status: one instance per server (keyed by its name), the latest of each kept. Its
         writer's liveliness is how clients learn within 1.5 s that a server died
         (docs/fleet.md): offered lease 1 s, asserted by the server every 250 ms; the reader's
         lease (1.5 s) is the time from the last assertion to "lost", and must be >= the
         writer's. MANUAL_BY_TOPIC, not AUTOMATIC: Fast DDS 2.9.1 lets any live AUTOMATIC
         writer keep a dead one alive (service_entities.h). -->
    <data_writer profile_name="adpro_status_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
      </qos>
    </data_writer>
    <data_reader profile_name="adpro_status_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>1</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
      </qos>
    </data_reader>
  </profiles>
</dds>
