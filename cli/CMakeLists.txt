add_executable(otquad main.cpp args.cpp mesh_input.cpp json_file.cpp spec_input.cpp cmd_check.cpp cmd_conformal.cpp cmd_run.cpp cmd_ot.cpp cmd_ot_solve.cpp)
target_link_libraries(otquad PRIVATE otquad_app otquad_core otquad_codec otquad_render otquad_flags)
