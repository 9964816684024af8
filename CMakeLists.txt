cmake_minimum_required(VERSION 3.16)
project(loader_dem CXX)
# The shell scripts in scripts/, bench/ and fuzz/ drive this source tree
# (build, test, demo, benchmarks): they are not installed. The plotting
# scripts a user runs are (cmake/ros.cmake).
#catkin_lint: ignore uninstalled_script

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

# The ROS wrapper is optional; the engine never needs it.
option(LOADER_DEM_ROS "Build the ROS node and tools (needs catkin)" ON)
if(LOADER_DEM_ROS)
  find_package(catkin REQUIRED COMPONENTS roscpp std_msgs geometry_msgs visualization_msgs
    diagnostic_msgs std_srvs tf2 tf2_ros tf2_geometry_msgs tf2_msgs rosbag roslib message_generation)
endif()

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(hwy REQUIRED)

# ------------------------------------------------- sanitizers (fuzz build)
# A separate build, with clang: fuzz/run configures build/fuzz with
# -DLOADER_DEM_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++. Every target in that build
# gets AddressSanitizer and UndefinedBehaviorSanitizer (set here, before the
# first target, so they apply to all); the fuzz targets (below) also link
# libFuzzer's driver.
option(LOADER_DEM_FUZZ "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
if(LOADER_DEM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LOADER_DEM_FUZZ needs clang++ (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g
    -fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=address,undefined)
endif()

# ------------------------------------------- catkin package (before targets)
if(LOADER_DEM_ROS)
  include(cmake/ros_package.cmake)
endif()

# ---------------------------------------------------------------- ROS-free core
add_library(loader_dem_core STATIC
  src/core/model.cpp
  src/core/state.cpp
  src/core/neighbours.cpp
  src/core/contacts.cpp
  src/core/pair_kernel.cpp
  src/core/forces.cpp
  src/core/integrate.cpp
  src/core/sleep.cpp
  src/core/step.cpp
  src/core/bucket.cpp
  src/core/trajectory.cpp
  src/core/scoop.cpp
  src/core/pile.cpp
  src/core/scene_setup.cpp
  src/core/checkpoint.cpp
  src/core/parallel.cpp
  src/core/guard.cpp
  src/core/timestep.cpp
  src/core/relax.cpp
  src/core/energy.cpp
  src/core/energy_budget.cpp
  src/core/safe_file.cpp
  src/core/sampler.cpp
  src/core/command.cpp
  src/core/session.cpp
  src/core/metrics.cpp
  src/core/predict.cpp
  src/core/regions.cpp
  src/core/earthmoving.cpp
)
target_include_directories(loader_dem_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# src/core holds the engine's internal headers (Scratch, the stages, the
# bucket, the pool): the core, its tests and the benchmarks include them by
# this path; nothing installed does.
target_include_directories(loader_dem_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/core)
set(LOADER_DEM_INTERNAL_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/src/core ${CMAKE_CURRENT_SOURCE_DIR}/src/io)
target_link_libraries(loader_dem_core PUBLIC Eigen3::Eigen Threads::Threads)
set_target_properties(loader_dem_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Without contraction (no a*b+c fused where one instruction set has FMA
# and another not) the scalar and the vectorized pair pass give the same
# bits. No errno from sqrt lets the pair loop vectorize.
target_compile_options(loader_dem_core PRIVATE -ffp-contract=off -fno-math-errno)
# The vectorized pair pass (src/core/pair_kernel.cpp) is written once with
# Google Highway, compiled for each instruction set and chosen at run time.
target_link_libraries(loader_dem_core PRIVATE hwy::hwy)

# File-reading edge: the scene schema and its YAML loader (yaml-cpp, no ROS).
add_library(loader_dem_io STATIC
  src/io/scene.cpp
  src/io/scene_checks.cpp
  src/io/scene_schema.cpp
  src/io/run_output.cpp
  src/io/science_output.cpp
  src/io/engine_deck.cpp
  src/io/energy_output.cpp
)
target_link_libraries(loader_dem_io PUBLIC loader_dem_core yaml-cpp nlohmann_json::nlohmann_json)
set_target_properties(loader_dem_io PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(LOADER_DEM_ROS)
  include(cmake/ros.cmake)
  set(LOADER_DEM_BIN_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
else()
  set(LOADER_DEM_BIN_DIR ${CMAKE_BINARY_DIR}/bin)
endif()

add_executable(dem_run src/tools/dem_run.cpp src/tools/engine_backend.cpp)
target_link_libraries(dem_run loader_dem_io)
# The engine back-end reads the io library's internal headers (engine_deck.h, science_output.h).
target_include_directories(dem_run PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/io)
set_target_properties(dem_run PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${LOADER_DEM_BIN_DIR})
# Batch prediction of candidate motions from one settled pile (docs/planning.md).
add_executable(dem_predict src/tools/dem_predict.cpp)
target_link_libraries(dem_predict loader_dem_io)
# Where it finds scripts/plot_candidates.py when it is not installed beside it.
target_compile_definitions(dem_predict PRIVATE LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(dem_predict PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${LOADER_DEM_BIN_DIR})

# --------------------------------------------------------------------- tests
include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  set(CORE_TESTS safe_file checkpoint contact_law forces integrate neighbours contacts sleep trajectory scoop pile scene state run_output
    sampler session hash command step geometry parallel bucket timestep staged relax energy
    energy_budget metrics predict candidates regions earthmoving engine_deck)
  foreach(t ${CORE_TESTS})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test/core/test_${t}.cpp)
      add_executable(test_${t} test/core/test_${t}.cpp)
      target_link_libraries(test_${t} loader_dem_io GTest::gtest GTest::gtest_main Threads::Threads)
      target_compile_definitions(test_${t} PRIVATE
        LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
        LOADER_DEM_DEM_RUN="$<TARGET_FILE:dem_run>"
        LOADER_DEM_DEM_PREDICT="$<TARGET_FILE:dem_predict>"
        LOADER_DEM_PARSE_BENCH="$<TARGET_FILE:parse_bench>")
      add_dependencies(test_${t} dem_run dem_predict parse_bench)
      add_test(NAME core.${t} COMMAND test_${t})
    endif()
  endforeach()
  # The deck writer is internal to src/io.
  target_include_directories(test_engine_deck PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/io)
endif()

# ----------------------------------------------------------------- benchmark
# The benchmark and stress programs read this source tree (scenes, results):
# developer tools, not installed.
#catkin_lint: ignore uninstalled_target
add_executable(dem_bench bench/dem_bench.cpp)
target_link_libraries(dem_bench loader_dem_io)
target_compile_definitions(dem_bench PRIVATE LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(dem_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${LOADER_DEM_BIN_DIR})
# Repeatable timing of the step loop from one mid-scoop state (A/B of engine changes).
add_executable(step_probe bench/step_probe.cpp)
target_link_libraries(step_probe loader_dem_io)
target_compile_definitions(step_probe PRIVATE LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(step_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${LOADER_DEM_BIN_DIR})
# Batch prediction throughput and each candidate's error (bench/results/batch.md).
add_executable(batch_bench bench/batch_bench.cpp)
target_link_libraries(batch_bench loader_dem_io)
target_compile_definitions(batch_bench PRIVATE LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(batch_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${LOADER_DEM_BIN_DIR})
# Scene-file parse time and peak memory against the length of particles.list.
add_executable(parse_bench bench/parse_bench.cpp)
target_link_libraries(parse_bench loader_dem_io)
set_target_properties(parse_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${LOADER_DEM_BIN_DIR})
if(BUILD_TESTING)
  # Keeps the benchmark code working; tiny sizes, nothing timed is asserted.
  add_test(NAME bench.smoke COMMAND dem_bench --smoke --out ${CMAKE_BINARY_DIR}/bench_smoke)
endif()

# ------------------------------------------------------------ Python module
# `import loader_dem` (pybind11 from Debian) over the same libraries: the
# package python/loader_dem, whose compiled part is loader_dem._core. In the
# catkin build it is on the workspace's Python path beside the generated
# loader_dem.msg and loader_dem.srv (catkin_python_setup in
# cmake/ros_package.cmake, the extension in the package's devel and install
# folders); in the plain build it is <build>/python/loader_dem. Not in the
# sanitizer build (fuzz/run), whose code a plain interpreter cannot load.
if(NOT LOADER_DEM_FUZZ)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)  # Debian's, not a pyenv or conda one earlier on PATH
  endif()
  # FindPython3 with the module part (catkin may have found Python3 without
  # it), which pybind11's new tools then use.
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG)
  if(pybind11_FOUND AND Python3_FOUND)
    pybind11_add_module(loader_dem_python MODULE python/loader_dem_module.cpp)
    target_link_libraries(loader_dem_python PRIVATE loader_dem_io)
    if(LOADER_DEM_ROS)
      set(LOADER_DEM_PYTHON_PACKAGE_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})
      # pybind11_add_module defines it, a macro catkin_lint does not know.
      #catkin_lint: ignore_once undefined_target
      install(TARGETS loader_dem_python LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})
    else()
      # Used from the build folder (PYTHONPATH): not installed.
      set(LOADER_DEM_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/python/loader_dem)
      configure_file(python/loader_dem/__init__.py ${LOADER_DEM_PYTHON_PACKAGE_DIR}/__init__.py COPYONLY)
    endif()
    set_target_properties(loader_dem_python PROPERTIES OUTPUT_NAME _core
      LIBRARY_OUTPUT_DIRECTORY ${LOADER_DEM_PYTHON_PACKAGE_DIR})
    if(BUILD_TESTING)
      # The catkin build tests the module as a workspace user imports it:
      # the devel space's environment and Python folder (named here too, as
      # catkin's environment snapshot leaves it out when configured from a
      # shell that had already sourced the workspace).
      if(LOADER_DEM_ROS)
        set(LOADER_DEM_PYTHON_ENV ${CATKIN_ENV} ${CMAKE_COMMAND} -E env
          PYTHONPATH=${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION})
      else()
        set(LOADER_DEM_PYTHON_ENV ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}/python)
      endif()
      add_test(NAME python.module
        COMMAND ${LOADER_DEM_PYTHON_ENV}
          LOADER_DEM_DEM_RUN=$<TARGET_FILE:dem_run> LOADER_DEM_DEM_PREDICT=$<TARGET_FILE:dem_predict>
          LOADER_DEM_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
          ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test/python/test_module.py)
    endif()
  else()
    message(WARNING "pybind11 (pybind11-dev) or the Python 3 headers not found: no Python module")
  endif()
endif()

# ------------------------------------------------------ stability stress suite
# dem_stress measures (docs/stability.md); the guard's tests assert.
add_executable(dem_stress bench/stress/dem_stress.cpp)
target_link_libraries(dem_stress loader_dem_io)
target_compile_definitions(dem_stress PRIVATE LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(dem_stress PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${LOADER_DEM_BIN_DIR})
if(BUILD_TESTING)
  foreach(t guard)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test/core/test_${t}.cpp AND NOT TARGET test_${t})
      add_executable(test_${t} test/core/test_${t}.cpp)
      target_link_libraries(test_${t} loader_dem_io GTest::gtest GTest::gtest_main Threads::Threads)
      target_compile_definitions(test_${t} PRIVATE LOADER_DEM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
      add_test(NAME core.${t} COMMAND test_${t})
    endif()
  endforeach()
  # Keeps the stress program working; small and short, nothing timed is asserted.
  add_test(NAME stress.quick COMMAND dem_stress --quick --out ${CMAKE_BINARY_DIR}/stress_quick)
endif()

# --------------------------------------------------------- libFuzzer targets
# Sanitizer flags: see LOADER_DEM_FUZZ at the top. Developer tools, built
# in their own build folder, never installed.
if(LOADER_DEM_FUZZ)
  #catkin_lint: ignore uninstalled_target
  foreach(f scene trajectory checkpoint)
    add_executable(fuzz_${f} fuzz/fuzz_${f}.cpp)
    target_link_libraries(fuzz_${f} loader_dem_io)
    target_link_options(fuzz_${f} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${f} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  endforeach()
  # Writes fuzz/corpus/checkpoint (seeds must come from fuzz_model()).
  add_executable(make_checkpoint_seeds fuzz/make_checkpoint_seeds.cpp)
  target_link_libraries(make_checkpoint_seeds loader_dem_core)
  set_target_properties(make_checkpoint_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()

# ------------------------------------ the engine's internal headers (src/core)
# Tests, benchmarks and fuzz targets that drive the stages or read Scratch.
foreach(t test_guard dem_bench step_probe dem_stress fuzz_checkpoint make_checkpoint_seeds)
  if(TARGET ${t})
    target_include_directories(${t} PRIVATE ${LOADER_DEM_INTERNAL_INCLUDE})
  endif()
endforeach()
if(BUILD_TESTING)
  foreach(t ${CORE_TESTS})
    if(TARGET test_${t})
      target_include_directories(test_${t} PRIVATE ${LOADER_DEM_INTERNAL_INCLUDE})
    endif()
  endforeach()
endif()

# ------------------------------------------------------------------ install
# What a user runs or links: the engine's libraries and public headers and
# dem_run (the ROS programs, launch files, config and rviz: cmake/ros.cmake).
# The benchmarks and stress programs read the source tree and stay there.
if(LOADER_DEM_ROS)
  install(TARGETS loader_dem_core loader_dem_io
    ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
  install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
  install(TARGETS dem_run dem_predict RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
else()
  # Plain CMake: the usual prefix layout (no catkin destinations here).
  include(GNUInstallDirs)
  install(TARGETS loader_dem_core loader_dem_io dem_run dem_predict
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # dem_predict draws candidates.png with it, from beside itself.
  install(PROGRAMS scripts/plot_candidates.py DESTINATION ${CMAKE_INSTALL_BINDIR})
  #catkin_lint: ignore_once wrong_install_destination
  install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${PROJECT_NAME})
endif()
