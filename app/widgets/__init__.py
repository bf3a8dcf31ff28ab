"""The app's widgets: camera and 3D views, the figure drawing, the timeline, the status panel."""
