"""Players: each module wires one closed loop (perception -> planner -> controller) into a world.

biomimetic.py   the thesis's chapter-2 player: `add_biomimetic_player(builder, world, scenario)`
adaptive.py     the player that chooses where along the predicted path to hit
momp.py         the learned player of chapter 3 (the mixture of motor primitives)
strategy.py     the scenario's strategy (uniform, or learned by IRL) the players aim with

Players are wiring: no logic lives here; every block they add is a system of its own package.
"""
