"""Behaviour: the Game, Body and Head state machines of the main loop (runtime/behaviour/behaviour.py)."""
