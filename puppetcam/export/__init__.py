"""Output of the pipeline: pictures of the fit (overlay), and the animation as BVH, glTF and JSON/CSV tables."""
