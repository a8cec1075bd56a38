cmake_minimum_required(VERSION 3.25)
project(segscale VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SEGSCALE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SEGSCALE_TSAN "Build with ThreadSanitizer (not together with SEGSCALE_SANITIZE)" OFF)
option(SEGSCALE_WERROR "Treat warnings as errors" ON)
# Off by default: a binary for this machine's instruction set (AVX2/AVX-512, FMA) runs the DEM
# about 12 % faster here (tests/bench, three paired runs) but not on older CPUs, so packages and
# container images stay generic. Build with it for a long campaign on your own machine.
option(SEGSCALE_NATIVE "Compile for this machine's CPU (-march=native)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(SEGSCALE_WERROR)
  add_compile_options(-Werror)
endif()
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 reports -Wrestrict falsely on inlined std::string concatenation at -O2/-O3
  # (GCC bug 105329); the warning is kept on every other compiler.
  add_compile_options(-Wno-restrict)
endif()
if(SEGSCALE_NATIVE)
  # GCC 12 warns falsely inside its own AVX-512 intrinsics headers (as inlined by Eigen).
  add_compile_options(-march=native -Wno-maybe-uninitialized)
endif()
if(SEGSCALE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SEGSCALE_TSAN)
  if(SEGSCALE_SANITIZE)
    message(FATAL_ERROR "SEGSCALE_TSAN and SEGSCALE_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(SUNDIALS 6 REQUIRED)
find_package(Threads REQUIRED)

# engine/ is pure physics and numerics; every other layer depends inward on it.
add_subdirectory(engine)
add_subdirectory(storage)
add_subdirectory(server)
add_subdirectory(api)

include(GNUInstallDirs)
install(TARGETS segscale RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES deploy/segscale.conf DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/segscale)
install(FILES README.md deploy/segscale.service DESTINATION ${CMAKE_INSTALL_DOCDIR})

enable_testing()
add_subdirectory(tests)
