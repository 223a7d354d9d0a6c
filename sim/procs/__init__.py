"""Process mode: each robot's software in its own OS process, reaching the simulated hardware only
through its shared-memory blackboard (host.py: the simulator's side; child.py: the robot process;
link.py: the tables and the handshake)."""
