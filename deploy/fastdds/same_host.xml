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
    <!-- Same host, processes of different users (adpro-server under systemd runs as its own
         user): Fast DDS 2.9.1 creates its shared-memory segments 0644, so a process cannot
         write into another user's, and the data of a shared-memory participant never reaches
         a peer of another user. UDP on loopback only: any local user, nobody off the host. -->
    <participant profile_name="adpro_same_host_udp">
      <rtps>
        <userTransports>
          <transport_id>adpro_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- adpro_same_host with DDS Security (docs/security.md). -->
    <participant profile_name="adpro_same_host_secure">
      <rtps>
        <userTransports>
          <transport_id>adpro_shm</transport_id>
          <transport_id>adpro_udp_loopback</transport_id>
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
