# Job runners now; the daemon, persistent queue, worker pool and lifecycle (issue 7) join them.
# Depends on storage/ and engine/ only.
add_library(segscale_server jobs/dem_job.cpp jobs/continuum_job.cpp queue.cpp)
target_link_libraries(segscale_server PUBLIC segscale_storage segscale_engine Threads::Threads)
