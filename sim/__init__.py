"""SITL-free simulation: JSBSim vehicles and guidance, in-flight monitoring, telemetry logs and
replay, and the PX4 stand-in (:mod:`sim.px4`: the mock MAVLink endpoint). Imports planner and
flight, never uavtp."""
