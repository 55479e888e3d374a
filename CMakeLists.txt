cmake_minimum_required(VERSION 3.16)
project(multicam_localization)

# Layout (see README.md "Layout"): every source is picked up by folder, so a new module, node,
# test or benchmark needs no edit here.
#   src/<module>/*.cpp        -> libmulticam_localization_core (ROS-free)
#   src/ros/*.cpp             -> libmulticam_localization_ros (message conversions, node helpers)
#   src/nodes/<name>.cpp      -> executable <name>
#   src/nodelets/*.cpp        -> libmulticam_localization_nodelets (nodelet_plugins.xml)
#   src/tools/*.cpp           -> mcloc (links the core only: runs without ROS)
#   test/<module>/*.cpp       -> gtest test_<module>
#   test/rostest/<name>.test  -> rostest (with test/rostest/<name>.cpp as its gtest node if present)
#   bench/<name>.cpp          -> bench_<name>

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

set(MCL_CORE_MODULES io camera ingest detect calib geometry motion stereo sim)
set(MCL_ROS_DEPS
  roscpp std_msgs std_srvs geometry_msgs sensor_msgs nav_msgs stereo_msgs diagnostic_msgs
  diagnostic_updater tf2 tf2_ros tf2_msgs tf2_geometry_msgs tf2_eigen message_filters cv_bridge
  image_transport camera_info_manager camera_calibration_parsers dynamic_reconfigure nodelet roslib)

find_package(catkin REQUIRED COMPONENTS ${MCL_ROS_DEPS} message_generation)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d ximgproc videoio aruco)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(apriltag REQUIRED)
find_package(CURL REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
# Debian ships cpp-httplib as a compiled library; its .pc adds the feature defines the ABI needs.
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)

# ---------------------------------------------------------------- messages, services, reconfigure
file(GLOB MCL_MSG_FILES RELATIVE ${PROJECT_SOURCE_DIR}/msg CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/msg/*.msg)
file(GLOB MCL_SRV_FILES RELATIVE ${PROJECT_SOURCE_DIR}/srv CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/srv/*.srv)
list(SORT MCL_MSG_FILES)
list(SORT MCL_SRV_FILES)
add_message_files(FILES ${MCL_MSG_FILES})
add_service_files(FILES ${MCL_SRV_FILES})
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs)

file(GLOB MCL_CFG_FILES RELATIVE ${PROJECT_SOURCE_DIR} CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cfg/*.cfg)
list(SORT MCL_CFG_FILES)
if(MCL_CFG_FILES)
  generate_dynamic_reconfigure_options(${MCL_CFG_FILES})
  # catkin_lint wants every executable file installed by name (it cannot expand the glob).
  install(PROGRAMS cfg/MjpegCamera.cfg DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES multicam_localization_core multicam_localization_ros
  CATKIN_DEPENDS ${MCL_ROS_DEPS} message_runtime
  DEPENDS OpenCV EIGEN3 CERES CURL
)

# ---------------------------------------------------------------- warnings for project code
set(MCL_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)
function(mcl_project_target target)
  target_compile_options(${target} PRIVATE ${MCL_WARNINGS})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/include)
endfunction()

# ---------------------------------------------------------------- ROS-free core
set(MCL_CORE_SOURCES)
foreach(module ${MCL_CORE_MODULES})
  file(GLOB module_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${module}/*.cpp)
  list(APPEND MCL_CORE_SOURCES ${module_sources})
endforeach()
list(SORT MCL_CORE_SOURCES)
add_library(multicam_localization_core ${MCL_CORE_SOURCES})
mcl_project_target(multicam_localization_core)
target_include_directories(multicam_localization_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(multicam_localization_core PUBLIC
  ${OpenCV_LIBS} Eigen3::Eigen Ceres::ceres apriltag::apriltag CURL::libcurl PkgConfig::TURBOJPEG
  nlohmann_json::nlohmann_json yaml-cpp Threads::Threads)
# Only src/ingest/mjpeg_server.cpp includes httplib.h; no public header exposes it.
target_link_libraries(multicam_localization_core PRIVATE PkgConfig::CPPHTTPLIB)
# The core must stay ROS-free: it gets neither catkin's include directories nor its libraries, and
# test/tools/test_core_is_ros_free.cpp scans the sources of every module in MCL_CORE_MODULES for ROS
# includes (Debian's ROS headers are in /usr/include, so the build alone cannot prove it).
target_compile_definitions(multicam_localization_core PUBLIC
  MCL_VERSION="${multicam_localization_VERSION}")

# ---------------------------------------------------------------- ROS glue
file(GLOB MCL_ROS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/ros/*.cpp)
list(SORT MCL_ROS_SOURCES)
add_library(multicam_localization_ros ${MCL_ROS_SOURCES})
mcl_project_target(multicam_localization_ros)
target_include_directories(multicam_localization_ros SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(multicam_localization_ros PUBLIC multicam_localization_core ${catkin_LIBRARIES})
add_dependencies(multicam_localization_ros ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})

function(mcl_ros_target target)
  mcl_project_target(${target})
  target_include_directories(${target} SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(${target} multicam_localization_ros)
  add_dependencies(${target} ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})
endfunction()

# ---------------------------------------------------------------- nodes and nodelets
set(MCL_INSTALL_TARGETS multicam_localization_core multicam_localization_ros)
file(GLOB MCL_NODE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/nodes/*.cpp)
list(SORT MCL_NODE_SOURCES)
foreach(node_source ${MCL_NODE_SOURCES})
  get_filename_component(node ${node_source} NAME_WE)
  add_executable(${node} ${node_source})
  mcl_ros_target(${node})
  list(APPEND MCL_INSTALL_TARGETS ${node})
endforeach()

file(GLOB MCL_NODELET_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/nodelets/*.cpp)
list(SORT MCL_NODELET_SOURCES)
if(MCL_NODELET_SOURCES)
  add_library(multicam_localization_nodelets ${MCL_NODELET_SOURCES})
  mcl_ros_target(multicam_localization_nodelets)
  list(APPEND MCL_INSTALL_TARGETS multicam_localization_nodelets)
endif()

# ---------------------------------------------------------------- mcloc (core only, no ROS)
file(GLOB MCL_TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/tools/*.cpp)
list(SORT MCL_TOOL_SOURCES)
add_executable(mcloc ${MCL_TOOL_SOURCES})
mcl_project_target(mcloc)
target_link_libraries(mcloc multicam_localization_core)
list(APPEND MCL_INSTALL_TARGETS mcloc)

# ---------------------------------------------------------------- benchmarks
# Each benchmark times ours and a peer interleaved in one run and prints the ratio (bench_common.hpp's
# clocks); none is a Google Benchmark fixture, so the package does not depend on it.
option(MCL_BUILD_BENCHMARKS "Build the benchmarks in bench/" ON)
if(MCL_BUILD_BENCHMARKS)
  file(GLOB MCL_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
  list(SORT MCL_BENCH_SOURCES)
  foreach(bench_source ${MCL_BENCH_SOURCES})
    get_filename_component(bench ${bench_source} NAME_WE)
    add_executable(bench_${bench} ${bench_source})
    mcl_ros_target(bench_${bench})
    target_compile_definitions(bench_${bench} PRIVATE
      MCL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MCL_BIN_DIR="${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}")
  endforeach()
  # bench_ingest also times FFmpeg's MJPEG decoder alone (the one VideoCapture runs), when its
  # headers are there (install-deps installs them).
  pkg_check_modules(LIBAV QUIET IMPORTED_TARGET libavcodec libswscale libavutil)
  if(LIBAV_FOUND AND TARGET bench_ingest)
    target_link_libraries(bench_ingest PkgConfig::LIBAV)
    target_compile_definitions(bench_ingest PRIVATE MCL_HAVE_LIBAV=1)
  endif()
endif()

# ---------------------------------------------------------------- tests
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  find_package(GTest REQUIRED)
  # test_tools checks the core modules for ROS includes; it takes the list from here.
  string(REPLACE ";" "," MCL_CORE_MODULES_CSV "${MCL_CORE_MODULES}")
  set(MCL_TEST_DEFINITIONS
    MCL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MCL_BIN_DIR="${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}"
    MCL_OPENCV_DATA_DIR="/usr/share/doc/opencv-doc/examples/data"
    MCL_VISP_DATA_DIR="/usr/share/visp-images-data"
    MCL_CORE_MODULES="${MCL_CORE_MODULES_CSV}")
  file(GLOB MCL_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/*)
  list(SORT MCL_TEST_DIRS)
  foreach(test_dir ${MCL_TEST_DIRS})
    get_filename_component(test_name ${test_dir} NAME)
    if(NOT IS_DIRECTORY ${test_dir} OR test_name STREQUAL "rostest" OR test_name STREQUAL "data")
      continue()
    endif()
    file(GLOB test_sources CONFIGURE_DEPENDS ${test_dir}/*.cpp)
    list(SORT test_sources)
    if(test_sources)
      catkin_add_gtest(test_${test_name} ${test_sources} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      mcl_ros_target(test_${test_name})
      target_link_libraries(test_${test_name} GTest::gtest_main)
      target_compile_definitions(test_${test_name} PRIVATE ${MCL_TEST_DEFINITIONS})
    endif()
  endforeach()
  # test/ingest runs an HTTP digest-auth camera of its own (cpp-httplib's server has no digest
  # auth; MD5 from OpenSSL, which libcpp-httplib-dev brings).
  find_package(OpenSSL REQUIRED)
  target_link_libraries(test_ingest PkgConfig::CPPHTTPLIB OpenSSL::Crypto)

  file(GLOB MCL_ROSTESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/rostest/*.test)
  list(SORT MCL_ROSTESTS)
  foreach(rostest_file ${MCL_ROSTESTS})
    get_filename_component(rostest_name ${rostest_file} NAME_WE)
    if(EXISTS ${PROJECT_SOURCE_DIR}/test/rostest/${rostest_name}.cpp)
      add_rostest_gtest(rostest_${rostest_name} ${rostest_file} ${PROJECT_SOURCE_DIR}/test/rostest/${rostest_name}.cpp)
      mcl_ros_target(rostest_${rostest_name})
      target_link_libraries(rostest_${rostest_name} GTest::gtest_main)
      target_compile_definitions(rostest_${rostest_name} PRIVATE ${MCL_TEST_DEFINITIONS})
    else()
      add_rostest(${rostest_file})
    endif()
  endforeach()
  # Even under make -jN (catkin_make's default is one job per core) the rostests run one at a time,
  # after the gtests: their nodes run on wall-clock time, and two of them side by side, or a gtest
  # beside one, would change the timing they check. The gtests run in parallel.
  foreach(prefix run_tests _run_tests)
    set(previous_run ${prefix}_${PROJECT_NAME}_gtest)
    foreach(rostest_file ${MCL_ROSTESTS})
      get_filename_component(rostest_file_name ${rostest_file} NAME)
      set(run ${prefix}_${PROJECT_NAME}_rostest_test_rostest_${rostest_file_name})
      add_dependencies(${run} ${previous_run})
      set(previous_run ${run})
    endforeach()
  endforeach()
endif()

# ---------------------------------------------------------------- install
install(TARGETS ${MCL_INSTALL_TARGETS}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# dynamic_reconfigure definitions are executable generators; ship them for reference.
if(MCL_CFG_FILES)
  install(DIRECTORY cfg/ DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/cfg USE_SOURCE_PERMISSIONS)
endif()
catkin_install_python(PROGRAMS scripts/bag_to_frames.py scripts/calibrate_on_start.py scripts/camera_frusta.py scripts/demo_report.py scripts/lab_launch.py scripts/record_demo.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# Developer scripts (dependencies, demo, benchmarks, fuzzing), shipped for reference.
install(PROGRAMS scripts/build-fuzzers scripts/install-deps scripts/one-camera-stretches scripts/replay-fusion scripts/run-benchmarks scripts/run-demo scripts/soak-cameras
  scripts/score_fusion_replay.py scripts/test-summary DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
