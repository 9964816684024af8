<!-- The paper's scoop, unattended: dem.launch plus scoop_commander, which sends
     the scene's penetrate-then-lift plan and, when it is done, asks the node,
     the recorder and rviz to shut down, then ends the launch as Ctrl-C would
     (no node is required: roslaunch reports the exit of a required one as
     "REQUIRED process has died").
     roslaunch loader_dem demo.launch [rviz:=true] [record:=true bag:=PATH] -->
<launch>
  <arg name="scene" default="$(find loader_dem)/config/paper.yaml"/>
  <arg name="scene_overrides" default="[]"/>
  <arg name="rviz" default="false"/>
  <arg name="record" default="true"/>
  <arg name="bag" default="/tmp/loader_dem_demo.bag"/>
  <arg name="timeout" default="600" doc="give up after this many wall seconds"/>

  <include file="$(find loader_dem)/launch/dem.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="scene_overrides" value="$(arg scene_overrides)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag" value="$(arg bag)"/>
    <arg name="node_name" value="loader_dem"/>
    <arg name="required" value="false"/>
  </include>

  <node pkg="loader_dem" type="scoop_commander" name="scoop_commander" output="screen">
    <param name="plan_topic" value="/loader_dem/scene_trajectory"/>
    <param name="timeout" value="$(arg timeout)"/>
    <param name="watch_node" value="/loader_dem"/>
    <rosparam param="end_nodes">[/loader_dem, /record_loader_dem, /rviz]</rosparam>
    <param name="end_launch" value="true"/>
  </node>
</launch>
