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

# The decode path: TurboJPEG through JpegDecoder, frames good and corrupt in sequence.
find_package(OpenCV 4 REQUIRED COMPONENTS core)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
add_executable(fuzz_jpeg_decode fuzz_jpeg_decode.cpp ${MCL_ROOT}/src/ingest/jpeg_codec.cpp)
target_include_directories(fuzz_jpeg_decode PRIVATE ${MCL_ROOT}/include)
target_compile_options(fuzz_jpeg_decode PRIVATE ${MCL_FUZZ_FLAGS})
target_link_options(fuzz_jpeg_decode PRIVATE ${MCL_FUZZ_FLAGS})
target_link_libraries(fuzz_jpeg_decode PRIVATE PkgConfig::TURBOJPEG opencv_core)
