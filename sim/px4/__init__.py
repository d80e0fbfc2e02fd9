"""The PX4 stand-in: a PX4-like autopilot around the simulator, served over MAVLink."""
