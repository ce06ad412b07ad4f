# models/: LiteViLNet — the C++ builder (litevilnet/) and the PyTorch reference (python/).
vilrt_add_subdirs()
