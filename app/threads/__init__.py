"""Work off the GUI thread: the capture worker, the solver process, the calibration board feedback."""
