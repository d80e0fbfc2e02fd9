"""Mission model: waypoints -> MAVLink mission items, .plan / WPL files, feasibility, upload.

Imports planner, never sim or uavtp.
"""
