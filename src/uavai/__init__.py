"""uavai: self-supervised UAV path planning in UAV-aided wireless networks by active inference.

Data flows one way: scenario -> channel -> optimizer -> demonstrations -> world model -> planners
-> mission -> experiments -> figures/report.
"""

__version__ = "0.1.0"
