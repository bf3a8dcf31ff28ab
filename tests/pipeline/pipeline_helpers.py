"""The held-session fixture's motion: three holds with moves between them."""

HOLD_S, MOVE_S, KEYS, FPS = 0.5, 0.3, 3, 30.0
