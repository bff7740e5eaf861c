# The geometry library: one static library per stage, composed by the pipeline.
# No HTTP, no JSON, no logging sinks, no globals (tests/support checks the include direction).
function(otquad_stage name)
  add_library(${name} STATIC ${ARGN})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC Eigen3::Eigen PRIVATE otquad_flags)
endfunction()

add_subdirectory(common)
add_subdirectory(linalg)
add_subdirectory(mesh)
add_subdirectory(conformal)
add_subdirectory(density)
add_subdirectory(ot)
add_subdirectory(quad)
add_subdirectory(pipeline)

add_library(otquad_core INTERFACE)
target_link_libraries(otquad_core INTERFACE otquad_pipeline)
