otquad_stage(otquad_common stats.cpp convex_domain.cpp serial_cholmod.cpp)
