find_package(doctest REQUIRED)
include(${doctest_DIR}/doctest.cmake)

# Shared test helpers: procedural meshes and the location of ../shared (optional).
add_library(otquad_test_support STATIC support/test_main.cpp support/test_data.cpp support/procedural_meshes.cpp support/landmarks.cpp)
target_include_directories(otquad_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_test_support PUBLIC doctest::doctest otquad_mesh PRIVATE otquad_flags)
target_compile_definitions(otquad_test_support PRIVATE
  OTQUAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One test program per area; every doctest case becomes its own ctest entry.
function(otquad_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE otquad_test_support otquad_flags)
  doctest_discover_tests(${name} PROPERTIES TIMEOUT 900)
endfunction()

add_subdirectory(support)
add_subdirectory(mesh)
add_subdirectory(linalg)
add_subdirectory(conformal)
add_subdirectory(density)
add_subdirectory(ot)
add_subdirectory(quad)
add_subdirectory(render)
add_subdirectory(pipeline)
if(OTQUAD_BUILD_SERVER)
  add_subdirectory(server)
  add_subdirectory(cli)  # borrows the server tests' schema check
endif()
