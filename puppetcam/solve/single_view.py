"""placeholder"""
def solve_single_view(fitter):
    raise NotImplementedError
