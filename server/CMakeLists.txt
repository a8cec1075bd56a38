# Daemon, persistent queue, worker pool and lifecycle (issue 7); depends on storage/ and engine/.
add_library(segscale_server INTERFACE)
target_link_libraries(segscale_server INTERFACE segscale_storage segscale_engine)
