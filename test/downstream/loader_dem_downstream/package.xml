<?xml version="1.0"?>
<package format="2">
  <name>loader_dem_downstream</name>
  <version>0.1.0</version>
  <description>Builds against the installed loader_dem and runs a short prediction in-process (a test, not for release).</description>
  <maintainer email="loader_dem@example.com">loader_dem maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>loader_dem</depend>
</package>
