"""Output of the pipeline: pictures of the fit (and, later, animation files)."""
