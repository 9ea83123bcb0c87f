<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the soft_quad graph (soft_quad_bringup.sim_graph.graph_env puts it in
  FASTRTPS_DEFAULT_PROFILES_FILE / FASTDDS_DEFAULT_PROFILES_FILE of every node, unless one of those is
  set already). rmw_fastrtps applies ROS QoS, ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE on top;
  only these timings come from here:

  * leaseAnnouncement 0.5 s (Fast DDS: 3 s): a participant that came up after another's initial
    announcements is found at the next periodic one. With 3 s the recorder finds the sim's
    publishers up to 3 s after the sim is ready, and every run starts that much later.
  * heartbeatPeriod 0.1 s (Fast DDS: 3 s): a stopping node waits until its reliable subscribers have
    acknowledged what it sent (soft_quad_core.rosnode.wait_for_acknowledgements), and a subscriber
    acknowledges on the writer's next heartbeat. With 3 s every node takes 0.5-1.9 s to exit.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="soft_quad_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="soft_quad_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
