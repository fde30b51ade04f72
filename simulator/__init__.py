"""hexafleet simulator: the lockstep six-rotor fleet plant and its MAVLink HIL server."""
