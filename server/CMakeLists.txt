add_subdirectory(eval)
add_subdirectory(export)
add_subdirectory(tools)
