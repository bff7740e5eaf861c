cmake_minimum_required(VERSION 3.25)
project(otquad VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OTQUAD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(OTQUAD_BUILD_TESTS "Build the doctest suites" ON)
option(OTQUAD_BUILD_SERVER "Build otquad-server" ON)
option(OTQUAD_BUILD_BENCH "Build the benchmark programs" ON)

# Dependencies: Debian bookworm packages only (scripts/install-deps.sh installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh CONFIG REQUIRED)   # CONFIG: CGAL ships a FindOpenMesh that would shadow it
find_package(CGAL REQUIRED)
find_package(TBB REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(valijson REQUIRED)
find_package(Threads REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(OPENBLAS_LIBRARY openblas)

add_library(otquad_cholmod INTERFACE)
target_include_directories(otquad_cholmod SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(otquad_cholmod INTERFACE ${CHOLMOD_LIBRARY})
if(OPENBLAS_LIBRARY)
  target_link_libraries(otquad_cholmod INTERFACE ${OPENBLAS_LIBRARY})
endif()

# Flags shared by every target of ours (warnings, sanitizers): an interface target, no global flags.
add_library(otquad_flags INTERFACE)
target_compile_options(otquad_flags INTERFACE -Wall -Wextra)
if(OTQUAD_SANITIZE)
  # -Wno-maybe-uninitialized: with the sanitizers' instrumentation GCC 12 reports that warning inside
  # system headers instantiated by our code (libstdc++'s std::regex through valijson, OpenMesh's
  # property push_back), never in the Release build; the sanitizers check those reads at run time.
  target_compile_options(otquad_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
                         -Wno-maybe-uninitialized)
  target_link_options(otquad_flags INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(app)
add_subdirectory(render)
add_subdirectory(codec)
add_subdirectory(cli)
if(OTQUAD_BUILD_SERVER)
  add_subdirectory(server)
endif()
if(OTQUAD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(OTQUAD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
