# runtime/: everything that executes — reference executor, then the engine and its backends.
vilrt_add_subdirs()
