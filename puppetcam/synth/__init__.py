"""Synthetic data with ground truth: pose problems (``problems``), a renderer of the puppet (``raster``,
``render``, ``disturb``), motions (``motion``, ``bvh_motion``, ``deepmimic``, ``retarget``) and session writing
(``session``, ``samples``)."""
