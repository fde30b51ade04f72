"""The vehicle's parameters: the table (params.yaml), presets (presets/) and their loader
(vehicle_params.py)."""
