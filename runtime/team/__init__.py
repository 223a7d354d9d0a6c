"""Team play (UPenn's TeamSPL.lua): team messages (message.py), roles by ETA (roles.py), the
cognition loop's team module (team.py) and its parameters (params.py, configs/team/team.toml)."""
