otquad_stage(otquad_common stats.cpp convex_domain.cpp single_blas_thread.cpp)
