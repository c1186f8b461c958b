"""Players: each module wires one closed loop (perception -> planner -> controller) into a world.

biomimetic.py   the thesis's chapter-2 player: `add_biomimetic_player(builder, world, scenario)`

Players are wiring: no logic lives here; every block they add is a system of its own package.
"""
