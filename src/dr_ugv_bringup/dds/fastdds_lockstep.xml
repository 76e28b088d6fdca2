<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of a lockstep graph (dr_ugv_experiments.graph sets FASTRTPS_DEFAULT_PROFILES_FILE to it for
  lockstep runs, unless the variable is already set). Every writer treats a sample as acknowledged 10 s
  after it is sent instead of waiting for each reader's positive ACK: a lockstep period is ~14 reliable
  deliveries, and the ACK traffic (a message back, a timer restarted on both sides) is a large part of
  their cost. Readers still NACK a sample they miss, and the writer resends it while it is in its history
  (KEEP_LAST depth, as with positive ACKs). Writers only: a reader with positive ACKs disabled would not
  match a writer that has them (any publisher outside the graph); a writer that has them disabled matches
  every reader. docs/architecture.md has the measurements. rmw_fastrtps gives a writer the profile named
  after its topic where there is one.
  Participants announce themselves every 250 ms instead of every 3 s: a participant that starts after the
  first announcements of another is otherwise found only at the next one, which held the start of a run
  for up to 3 s (docs/performance.md). The scenario runner loads this file for its own participant too.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="dr_ugv_lockstep_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="dr_ugv_lockstep_writer" is_default_profile="true">
      <qos>
        <disablePositiveAcks>
          <enabled>true</enabled>
          <duration><sec>10</sec></duration>
        </disablePositiveAcks>
      </qos>
    </data_writer>
    <!-- Statements whose delivery a process waits for (wait_for_all_acked) before it exits: positive ACKs. -->
    <data_writer profile_name="/publish_counts">
      <qos><disablePositiveAcks><enabled>false</enabled></disablePositiveAcks></qos>
    </data_writer>
    <data_writer profile_name="/run_outcome">
      <qos><disablePositiveAcks><enabled>false</enabled></disablePositiveAcks></qos>
    </data_writer>
  </profiles>
</dds>
