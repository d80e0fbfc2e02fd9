"""SITL-free simulation: JSBSim vehicles and guidance, the mock PX4 MAVLink endpoint,
in-flight monitoring, telemetry logs and replay. Imports planner and flight, never uavtp."""
