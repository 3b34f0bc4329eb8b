<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS 2.9 profiles of the terrain pipeline. Services choose a participant profile by
  name (TransportOptions.participant_profile) and every topic has a data_writer/data_reader
  profile (common/transport/include/terrain/transport/topics.h).

  Participant profiles
    terrain_participant      shared memory (16 MiB segments, for multi-MB frames) + UDPv4;
                             the default, all on one machine or across hosts.
    terrain_participant_udp  UDPv4 only (loopback benchmarks, hosts without /dev/shm).
    terrain_participant_shm  shared memory only (same host).
    terrain_participant_wifi UDPv4 only, RTPS messages of at most 1400 bytes: a sample is cut
                             into DDS fragments that fit one Ethernet/WiFi frame, so one lost
                             packet costs one fragment's repair, not a whole 64 KB datagram's
                             (robot <-> workstation; with ROS_DISCOVERY_SERVER=IP:PORT the
                             participants are clients of a Fast DDS Discovery Server: no multicast).
  TERRAIN_DDS_PARTICIPANT_PROFILE=NAME selects the participant profile of every service.

  Topic profiles
    sensor_stream            best-effort, volatile, keep-last 4, asynchronous (frames)
    sensor_stream_reliable   reliable, volatile, keep-last 64 (replay, tests: no frame lost)
    sensor_stream_durable    reliable, transient-local, keep-last 64 (fault tolerance: a
                             restarted octree gets the frames since its last snapshot again)
    pose_stream              reliable, transient-local, keep-last 256 (small, must not be lost:
                             a reader that matches late still gets the recent poses)
    map_state                reliable, transient-local, keep-last 1 per key, unlimited keys
                             (block features, voxel columns, grid tiles, plan request/result)
    map_state_frequent       map_state with 4 samples per key in the writer (block labels:
                             republished several times a second per region)
    request_reply            reliable, volatile, keep-last 64 (grid queries, plan cancel)
    status                   best-effort, volatile, keep-last 1 (heartbeat, progress)
  Reliable writers send heartbeats every 0.2 s (repairs and acknowledgments on lossy links).
  History memory: DYNAMIC_REUSABLE on every writer and reader. The default
  (PREALLOCATED_WITH_REALLOC) reserves allocated_samples payloads of the type's maximum
  serialized size, which fastddsgen computes for unbounded sequences as if they held 100
  elements: for PlanResult (states, transitions, phases, swings) 2.4 GB each, 156 GB of
  address space per process holding a result reader and writer. Untouched, but fork() of such
  a process failed with ENOMEM (overcommit heuristic). Payloads now grow to the sizes sent.

  Large samples: the SHM segment is 16 MiB (the default 512 KiB silently fails on larger
  samples); useBuiltinTransports=false so the custom transports replace the default ones.
  Writers of large data publish asynchronously (fragmented samples, flow control).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>terrain_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <maxMessageSize>16777216</maxMessageSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>terrain_udp_small</transport_id>
        <type>UDPv4</type>
        <maxMessageSize>1400</maxMessageSize>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>terrain_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="terrain_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>terrain_shm</transport_id>
          <transport_id>terrain_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="terrain_participant_udp">
      <rtps>
        <userTransports>
          <transport_id>terrain_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="terrain_participant_wifi">
      <rtps>
        <userTransports>
          <transport_id>terrain_udp_small</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="terrain_participant_shm">
      <rtps>
        <userTransports>
          <transport_id>terrain_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- sensor_stream -->
    <data_writer profile_name="sensor_stream">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="sensor_stream">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- sensor_stream_reliable -->
    <data_writer profile_name="sensor_stream_reliable">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <!-- Heartbeat 0.2 s (Fast DDS default 3 s): a sample lost on a lossy link (WiFi) is
           repaired within a fraction of a second, and acknowledgments arrive as fast. -->
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="sensor_stream_reliable">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- sensor_stream_durable: sensor_stream_reliable, transient-local: a restarted reader
         (terrain-octree after a crash) gets the last 64 frames again; the writer holds them
         (64 x frame size of memory). -->
    <data_writer profile_name="sensor_stream_durable">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="sensor_stream_durable">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- pose_stream -->
    <data_writer profile_name="pose_stream">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>256</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <!-- Heartbeat 0.2 s (Fast DDS default 3 s): a sample lost on a lossy link (WiFi) is
           repaired within a fraction of a second, and acknowledgments arrive as fast. -->
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="pose_stream">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>256</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- map_state: the latest sample of every key reaches late joiners -->
    <data_writer profile_name="map_state">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>0</max_samples>
          <max_instances>0</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <!-- Heartbeat 0.2 s (Fast DDS default 3 s): a sample lost on a lossy link (WiFi) is
           repaired within a fraction of a second, and acknowledgments arrive as fast. -->
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="map_state">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>0</max_samples>
          <max_instances>0</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- map_state_frequent: map_state with four samples per key in the writer, for
         terrain/block_labels: the classifier republishes a region's labels many times a second
         while regions arrive. With one sample per key, a batch still in fragments on a lossy
         link (WiFi profile: 1400-byte messages) was replaced, the writer sent a GAP for it, and
         Fast DDS 2.9.1's reader left the half-assembled change in its history
         (StatefulReader::processGapMsg looks up the GAP's bitmap entries by the wrong sequence
         number) and then aborted (DataReaderHistory::update_instance_nts): terrain-octree on the
         robot right after start, in 2 of 8 runs of robot_workstation_test (0 of 3 after). A
         late joiner gets up to four batches per region, oldest first; the octree applies them
         in order. Tried for block features and voxel columns too (2026-12-21): terrain-grid
         still aborted on reconnection after the link cut (2 of 2 runs) and the robot -> workstation
         traffic of the test nearly doubled (186-194 MB against about 100 MB), so they stay
         at one sample per key; a restarted grid converges (tile versions, grid_node.cpp). -->
    <data_writer profile_name="map_state_frequent">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>0</max_samples>
          <max_instances>0</max_instances>
          <max_samples_per_instance>4</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="map_state_frequent">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>0</max_samples>
          <max_instances>0</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- request_reply -->
    <data_writer profile_name="request_reply">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <!-- Heartbeat 0.2 s (Fast DDS default 3 s): a sample lost on a lossy link (WiFi) is
           repaired within a fraction of a second, and acknowledgments arrive as fast. -->
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="request_reply">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- status -->
    <data_writer profile_name="status">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="status">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
