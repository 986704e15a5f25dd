"""The ``exudyn`` and ``exudyn-tree`` backends: their models, the shared driver, the kernels."""
