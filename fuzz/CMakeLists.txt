# libFuzzer targets, built with clang by scripts/build-fuzzers (`make fuzz`), outside catkin: they
# compile the pure core sources they exercise directly, with ASan + UBSan.
cmake_minimum_required(VERSION 3.16)
project(multicam_localization_fuzz CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(MCL_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
set(MCL_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)

add_executable(fuzz_mjpeg_parser fuzz_mjpeg_parser.cpp ${MCL_ROOT}/src/ingest/mjpeg_parser.cpp)
target_include_directories(fuzz_mjpeg_parser PRIVATE ${MCL_ROOT}/include)
target_compile_options(fuzz_mjpeg_parser PRIVATE ${MCL_FUZZ_FLAGS})
target_link_options(fuzz_mjpeg_parser PRIVATE ${MCL_FUZZ_FLAGS})
