<?xml version="1.0"?>
<!-- dcl-gcs dialect: inter-robot ranges (per vehicle, or batched by a gateway with 32-bit
     node ids) and the emulator's ground truth.
     Message ids in 52100-59999 (unallocated). Regenerate with
     `python -m bridges.dialect.generate` and commit bridges/dialect/generated/dcl.py. -->
<mavlink>
  <include>common.xml</include>
  <version>1</version>
  <dialect>0</dialect>
  <enums>
    <enum name="DCL_RANGE_SENSOR">
      <description>Kind of sensor that measured an inter-robot range.</description>
      <entry value="0" name="DCL_RANGE_SENSOR_OTHER"><description>Other or unknown sensor.</description></entry>
      <entry value="1" name="DCL_RANGE_SENSOR_UWB"><description>Ultra-wideband two-way ranging.</description></entry>
      <entry value="2" name="DCL_RANGE_SENSOR_RF"><description>Radio signal strength or time of flight.</description></entry>
      <entry value="3" name="DCL_RANGE_SENSOR_ACOUSTIC"><description>Acoustic time of flight.</description></entry>
      <entry value="4" name="DCL_RANGE_SENSOR_OPTICAL"><description>Optical (lidar, camera) range.</description></entry>
    </enum>
  </enums>
  <messages>
    <message id="52100" name="DCL_RANGE">
      <description>A range measured by the sending system (its system id is the source) to another system.</description>
      <field type="uint64_t" name="time_usec" units="us">Sender time of the measurement (since boot or UNIX epoch).</field>
      <field type="float" name="distance" units="m">Measured range to the target (slant range when altitudes differ).</field>
      <field type="float" name="distance_std" units="m">1-sigma uncertainty of the distance.</field>
      <field type="uint8_t" name="target_system">System id of the vehicle ranged to.</field>
      <field type="uint8_t" name="sensor_type" enum="DCL_RANGE_SENSOR">Sensor that measured the range.</field>
    </message>
    <message id="52101" name="DCL_GROUND_TRUTH">
      <description>Ground truth of one robot, sent only by a simulator (the dcl-gcs emulator) from its own system id, for scoring. Estimators must never read it.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulator time.</field>
      <field type="float" name="x" units="m">True x of the robot in the simulator's frame.</field>
      <field type="float" name="y" units="m">True y of the robot in the simulator's frame.</field>
      <field type="float" name="z" units="m">True height of the robot above the ground plane.</field>
      <field type="uint8_t" name="robot_system">System id of the robot this truth is about.</field>
    </message>
    <message id="52102" name="DCL_RANGE_BATCH">
      <description>Up to 12 ranges between nodes (UWB tags or anchors, by 32-bit node id), forwarded by a gateway (its system id is the source, and is not a robot). A node id is the robot's id; a vehicle that is also a MAVLink system uses its system id as node id. Entries past count are ignored (send them as zeros).</description>
      <field type="uint64_t" name="time_usec" units="us">Gateway time the batch was sent (since boot or UNIX epoch).</field>
      <field type="uint32_t[12]" name="time_offset_usec" units="us">Age of each range at time_usec.</field>
      <field type="uint32_t[12]" name="source_node">Node id that measured each range (1 or more).</field>
      <field type="uint32_t[12]" name="target_node">Node id each range was measured to (1 or more).</field>
      <field type="float[12]" name="distance" units="m">Measured ranges (slant ranges when altitudes differ).</field>
      <field type="float[12]" name="distance_std" units="m">1-sigma uncertainty of each range.</field>
      <field type="uint8_t" name="count">Number of valid entries (0 to 12).</field>
      <field type="uint8_t" name="sensor_type" enum="DCL_RANGE_SENSOR">Sensor that measured the ranges.</field>
    </message>
    <message id="52103" name="DCL_NODE_TRUTH_BATCH">
      <description>Ground truth of up to 15 nodes by node id, sent only by a simulator (the dcl-gcs emulator) from its own system id, for scoring. Estimators must never read it.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulator time.</field>
      <field type="uint32_t[15]" name="node">Node id of each robot.</field>
      <field type="float[15]" name="x" units="m">True x of each robot in the simulator's frame.</field>
      <field type="float[15]" name="y" units="m">True y of each robot in the simulator's frame.</field>
      <field type="float[15]" name="z" units="m">True height of each robot above the ground plane.</field>
      <field type="uint8_t" name="count">Number of valid entries (0 to 15).</field>
    </message>
  </messages>
</mavlink>
