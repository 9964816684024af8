cmake_minimum_required(VERSION 3.16)
project(loader_dem_downstream CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# Only what a controller in C++ needs: the engine, found through catkin.
find_package(catkin REQUIRED COMPONENTS loader_dem)
catkin_package()

include_directories(${catkin_INCLUDE_DIRS})
add_executable(${PROJECT_NAME}_predict src/predict.cpp)
target_link_libraries(${PROJECT_NAME}_predict ${catkin_LIBRARIES})
# The installed scene file, next to the installed package's CMake config.
target_compile_definitions(${PROJECT_NAME}_predict PRIVATE
  LOADER_DEM_SHARE_DIR="${loader_dem_DIR}/..")
install(TARGETS ${PROJECT_NAME}_predict RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
