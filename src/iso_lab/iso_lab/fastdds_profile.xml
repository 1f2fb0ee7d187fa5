<?xml version="1.0" encoding="UTF-8" ?>
<!--
  isolab's Fast DDS profile (rmw_fastrtps_cpp): every isolab node loads it through
  FASTRTPS_DEFAULT_PROFILES_FILE unless that variable is already set (docs/ROS.md, "Speed").
  The ROS QoS of each topic (history, reliability, durability) still comes from the nodes.

  Writer nackSupressionDuration 10 ms (Fast DDS default 0): after sending a sample the writer
  ignores NACKs for it for 10 ms. With 0, every sample sent to a reliable reader re-arms a timer
  and wakes the participant's event thread (about 20 extra thread wake-ups per loop step across
  the graph); with 10 ms the timer stays armed and fires at most every 10 ms. Delivery is
  unchanged (RELIABLE, KEEP_ALL): a lost sample is still repaired.

  Writer heartbeatPeriod 100 ms (default 3 s): readers acknowledge at least every 100 ms. The
  default relies on heartbeats piggybacked on the data every "send buffer" of bytes, which the
  larger segment below makes 4 MiB (about 13,000 samples); a KEEP_ALL writer's history holds at
  most 5,000 unacknowledged samples, so a 15 s passive run at about 2,000 steps/s filled it and the
  plant's publish failed ("cannot publish data"). 100 ms keeps it at a few hundred.

  Writer reliability max_blocking_time 10 s (default 100 ms; the kind still comes from the ROS
  QoS): when a reader lags by a full KEEP_ALL history (5,000 samples), the publish waits for it,
  which is the loop's intended backpressure, instead of failing after 100 ms. The recorder is the
  one reader that can lag: a passive loop with the plant under SCHED_FIFO runs at about 3,500
  steps/s, faster than the recorder can write, and the table's publish failed mid-run.

  Transports: the builtin pair (shared memory + UDPv4), with a deeper shared-memory port queue
  (8192 descriptors instead of 512) and a larger segment (4 MiB instead of 512 KiB; pages are
  used only as touched). The recorder is off the lock-step loop and may fall behind in bursts,
  above all while the critical path runs under SCHED_FIFO; with the default queue a burst of
  more than ~40 ms overflowed it, and the dropped samples waited for the reliable repair (lost
  for good when the writer died first, as in the commander-kill fault test).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>isolab_shm</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>
        <port_queue_capacity>8192</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>isolab_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="isolab_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>isolab_shm</transport_id>
          <transport_id>isolab_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="isolab_default_writer" is_default_profile="true">
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time>
            <sec>10</sec>
            <nanosec>0</nanosec>
          </max_blocking_time>
        </reliability>
      </qos>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
        <nackSupressionDuration>
          <sec>0</sec>
          <nanosec>10000000</nanosec>
        </nackSupressionDuration>
      </times>
    </data_writer>
  </profiles>
</dds>
