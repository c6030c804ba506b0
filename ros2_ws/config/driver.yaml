# Driver node parameters (ROS 2 params-file layout).
driver:
  ros__parameters:
    # A shipped route or cycle (paper_route, wltc_class3b, ...) or a .yaml / .csv file path.
    route: paper_route
