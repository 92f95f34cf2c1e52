add_subdirectory(eval)
add_subdirectory(export)
add_subdirectory(service)
add_subdirectory(tools)
