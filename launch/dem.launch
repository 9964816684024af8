<!-- The loader_dem node with its documented parameters (config/node.yaml).
     roslaunch loader_dem dem.launch [scene:=PATH] [rviz:=true] [record:=true bag:=PATH]
     record:=true runs rosbag record on the force, wrench and tf topics (and the
     commands, so bag_predict can replay the bag). -->
<launch>
  <arg name="scene" default="$(find loader_dem)/config/paper.yaml" doc="scene YAML"/>
  <arg name="scene_overrides" default="[]" doc="YAML list of key=value scene overrides"/>
  <arg name="rviz" default="false" doc="start rviz with rviz/loader_dem.rviz"/>
  <arg name="record" default="false" doc="record force, wrench and tf with rosbag"/>
  <arg name="bag" default="/tmp/loader_dem.bag" doc="bag path for record:=true"/>
  <arg name="node_name" default="loader_dem" doc="name of the DEM node"/>
  <arg name="use_sim_time" default="false" doc="follow /clock instead of wall time"/>
  <arg name="pose_source" default="trajectory" doc="trajectory: follow bucket_trajectory; tf: follow pile -> bucket on tf"/>
  <arg name="required" default="true" doc="end the launch when the node exits (tests that must see a crash set false)"/>

  <param if="$(arg use_sim_time)" name="/use_sim_time" value="true"/>

  <node pkg="loader_dem" type="dem_node" name="$(arg node_name)" output="screen" required="$(arg required)">
    <rosparam command="load" file="$(find loader_dem)/config/node.yaml"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="pose_source" value="$(arg pose_source)"/>
    <rosparam param="scene_overrides" subst_value="true">$(arg scene_overrides)</rosparam>
  </node>

  <node if="$(arg record)" pkg="rosbag" type="record" name="record_loader_dem"
        args="-O $(arg bag) /resistive_force /wrench /tf /tf_static /bucket_trajectory"/>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find loader_dem)/rviz/loader_dem.rviz"/>
</launch>
