"""uavtp: UAV trajectory planning (ACO-APF), PX4/MAVLink missions, SITL-free flight simulation."""

__version__ = "0.1.0"
