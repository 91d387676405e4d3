<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for a_star_mpc_planner on two machines: a_star_node on a base station,
  mpc_node (and the robot's drivers) on the robot, over Wi-Fi that loses packets.

  Turn it on in every process of both machines (the nodes, RViz, ros2 CLI):
    export FASTRTPS_DEFAULT_PROFILES_FILE=$(ros2 pkg prefix a_star_mpc_planner)/share/a_star_mpc_planner/config/fastdds_two_machines.xml
  or `ros2 launch a_star_mpc_planner full_stack.launch.py two_machines:=true`.
  It only changes how samples travel, not which topics match: the QoS stay the package's.
  docs/A_STAR_MPC_PLANNER.md, "Planner on another machine", explains it.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- UDP datagrams of at most 1400 bytes: under the 1500-byte Wi-Fi MTU with the IP
           and UDP headers, so the IP layer never fragments them. A big sample (the 38 kB
           map, the 11 kB path) travels as DDS fragments instead, and a reliable writer
           resends only a lost fragment (a NACKFRAG), not the whole sample. (IP fragments
           are all-or-nothing: at 10 % loss a 27-fragment map arrives whole 6 % of the
           time.) -->
      <transport_descriptor>
        <transport_id>udp_max_1400</transport_id>
        <type>UDPv4</type>
        <maxMessageSize>1400</maxMessageSize>
      </transport_descriptor>
      <!-- Shared memory between processes on one machine, as Fast DDS's default does. -->
      <transport_descriptor>
        <transport_id>shared_memory</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="a_star_mpc_two_machines" is_default_profile="true">
      <rtps>
        <!-- these two transports instead of the built-in ones (UDP of 64 kB, and SHM) -->
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>shared_memory</transport_id>
          <transport_id>udp_max_1400</transport_id>
        </userTransports>
      </rtps>
    </participant>

    <!-- Every writer (the ROS QoS, set by the nodes, still apply on top). -->
    <data_writer profile_name="a_star_mpc_writer" is_default_profile="true">
      <times>
        <!-- A reliable writer announces what it holds (a HEARTBEAT) every 100 ms instead of
             every 3 s, while a reader has not acknowledged a sample. The reader answers with
             what it lacks, so a lost path or map fragment is resent within about 100 ms
             plus a round trip, below mpc_node's path_timeout (2 s); a reader of the
             keep-last-1 path also learns within it that an older, replaced path will never
             come and takes the newest. The cost is one small message per 100 ms per
             unacknowledged reader. -->
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
