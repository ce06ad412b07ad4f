vilrt_add_subdirs()
