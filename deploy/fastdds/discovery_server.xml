<?xml version="1.0" encoding="UTF-8"?>
<!--
  Discovery Server profile: large fleets, and networks without multicast. Every participant
  (servers, robots, tools) is a discovery CLIENT of one Fast DDS Discovery Server and learns
  the others from it instead of announcing itself to all by multicast; data still flows
  directly between the participants, over UDPv4 as in lan.xml (docs/fleet.md).
  Start the discovery server (fastdds-tools), on a host every participant can reach:
    fastdds discovery -i 0 -l 0.0.0.0 -p 11811
  and set its address below (127.0.0.1:11811 serves one host). Then use
  dds.profiles_file: fastdds/discovery_server.xml, participant_profile: adpro_discovery_client
  in the server's YAML, and --profiles deploy/fastdds/discovery_server.xml --profile
  adpro_discovery_client on adpro and adpro-sim-controller.
  The prefix is the one `fastdds discovery -i 0` takes (server id 0).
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
