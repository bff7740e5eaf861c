# Process set-up shared by the executables (cli/, server/).
add_library(otquad_app STATIC process_memory.cpp)
target_include_directories(otquad_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_app PRIVATE otquad_flags)
