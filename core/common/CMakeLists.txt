otquad_stage(otquad_common stats.cpp)
