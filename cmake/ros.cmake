# ROS wrapper: the node, bag replay and rostests. Included from
# CMakeLists.txt only when LOADER_DEM_ROS is on, after cmake/ros_package.cmake.
# The wrapper: everything but main(), so tests and tools link the same code.
add_library(loader_dem_ros STATIC
  src/ros/intake.cpp
  src/ros/bounds.cpp
  src/ros/conversions.cpp
  src/ros/params.cpp
  src/ros/markers.cpp
  src/ros/tf_follow.cpp
  src/ros/dem_node.cpp
  src/ros/dem_node_predict.cpp
)
# The ROS headers, for the wrapper, its programs and its tests alike (the
# generated message headers come with generate_messages()).
include_directories(${catkin_INCLUDE_DIRS})
target_include_directories(loader_dem_ros PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src/ros)
target_link_libraries(loader_dem_ros PUBLIC loader_dem_io ${catkin_LIBRARIES} Threads::Threads)
add_dependencies(loader_dem_ros ${PROJECT_NAME}_generate_messages_cpp)

add_executable(dem_node src/ros/main.cpp)
target_link_libraries(dem_node loader_dem_ros)
add_executable(scoop_commander src/ros/scoop_commander.cpp)
target_link_libraries(scoop_commander loader_dem_ros)
add_executable(bag_predict src/tools/bag_predict.cpp src/tools/bag_reader.cpp)
target_link_libraries(bag_predict loader_dem_ros)

install(TARGETS bag_predict dem_node scoop_commander
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY config launch rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# The plotting scripts a user runs on dem_run's and the node's outputs.
catkin_install_python(PROGRAMS scripts/plot_bag.py scripts/plot_paper.py scripts/plot_science.py
  scripts/ensemble_band.py scripts/plot_candidates.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# Two tiers (as robot_localization): a gtest with no master for the
# conversions, plans and session, and rostests against a real master. The
# rostests load config/node.yaml and override only a small pile.
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  foreach(t conversions plan bounds)
    catkin_add_gtest(test_ros_${t} test/ros/test_${t}.cpp)
    target_link_libraries(test_ros_${t} loader_dem_ros ${GTEST_MAIN_LIBRARIES})
    target_compile_definitions(test_ros_${t} PRIVATE
      LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endforeach()
  # Each .test includes launch/dem.launch (config/node.yaml) and overrides only
  # a 60-disc pile (and use_sim_time where the test drives /clock).
  foreach(t node markers services reject flood tf_follow hostile bag_predict predict_batch bounds)
    add_rostest(test/ros/${t}.test DEPENDENCIES dem_node bag_predict scoop_commander)
  endforeach()
  # rviz needs an X display: the screenshot test runs under xvfb-run.
  find_program(XVFB_RUN xvfb-run)
  find_program(IMAGEMAGICK_IMPORT import)
  if(XVFB_RUN AND IMAGEMAGICK_IMPORT)
    # ${CATKIN_ENV}: the workspace environment, as catkin's own test entries use.
    add_test(NAME ros.rviz_screenshot
      COMMAND ${CATKIN_ENV} ${XVFB_RUN} -a -s "-screen 0 1280x720x24"
        rostest ${CMAKE_CURRENT_SOURCE_DIR}/test/ros/rviz.test)
  else()
    message(WARNING "xvfb-run or ImageMagick import missing: no rviz screenshot test")
  endif()
endif()
