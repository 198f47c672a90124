<?xml version="1.0" encoding="UTF-8"?>
<!-- The Fast DDS profile of every TrafficFluid node process (tf_common.qos.middleware_profile,
     applied by tf_common.runtime.run_main unless the user names a profile file of their own).
     A recorder starved of CPU falls behind the 300-450 best-effort commands
     of every step. With the defaults (a 512 KB shared-memory segment per writing process,
     a 512-sample port queue per reader process, a 5000-sample reader history) the samples
     of such a backlog were dropped: 4652 of 180,000 commands lost (n = 300, 2 hosts, 600
     steps, load ~6 on 2 cores), in bursts of 10-16 steps. With the recorder alone given
     larger queues, still 1226-2873; with every process given these: 0. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tf_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
        <port_queue_capacity>16384</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>tf_udp</transport_id>
        <type>UDPv4</type>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="trafficfluid" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>tf_shm</transport_id>
          <transport_id>tf_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_reader profile_name="trafficfluid_reader" is_default_profile="true">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>2000000</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>2000000</max_samples_per_instance>
          <allocated_samples>1000</allocated_samples>
        </resourceLimitsQos>
      </topic>
    </data_reader>
  </profiles>
</dds>
