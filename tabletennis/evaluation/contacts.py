"""What an episode's arm motion touched, measured on the geometry itself: how deep any of the arm's
collision shapes (links and blade) went into the table, and how deep the blade went into the arm's
own links 1-6.

The world's plant filters the blade from the links (world.py: their contact would be a stiff force
no real arm would survive, not part of the game), and the planner checks its plans against the table
with points (planning/clearance.py). This check is independent of both: its own plant and SceneGraph
with the same model files and no blade-link filter, queried by signed distance at the logged postures.
The blade is welded to link 7's flange, so that pair is not counted.

    ArmContacts(scene).depths(q)  ->  (table_depth_m, racket_link_depth_m)   (0 when clear)
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig
from tabletennis.world.models import add_scene, collision_geometry_ids


class ArmContacts:
    """Signed-distance queries of the arm against the table and of the blade against the links."""

    def __init__(self, scene: SceneConfig):
        if not isinstance(scene, SceneConfig):
            raise ConfigError(f"ArmContacts needs a SceneConfig, got {scene!r}")
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
        handles = add_scene(plant, scene, include_ball=False, include_floor=False)
        plant.Finalize()
        g = collision_geometry_ids(plant, handles)
        links = []
        for body_index in plant.GetBodyIndices(handles.wam):
            links += plant.GetCollisionGeometriesForBody(plant.get_body(body_index))
        link7 = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("wam_link_7", handles.wam))
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(GeometrySet(g["racket_blade"]),
                                                        GeometrySet(link7)))
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant = plant
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._wam = handles.wam
        self._table = {g["table"], g["net"]}
        self._blade = g["racket_blade"]
        self._arm = set(links) | {self._blade}
        self._links = set(links) - set(link7)

    def depths(self, q: np.ndarray) -> tuple[float, float]:
        """(deepest penetration of an arm shape into the table or net, deepest of the blade into a
        link) over the postures q (N x 7) [m]; 0 where nothing touches."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        table = link = 0.0
        for qk in q:
            self._plant.SetPositions(self._plant_context, self._wam, qk)
            query = self._plant.get_geometry_query_input_port().Eval(self._plant_context)
            for pair in query.ComputePointPairPenetration():
                a, b = pair.id_A, pair.id_B
                if (a in self._table and b in self._arm) or (b in self._table and a in self._arm):
                    table = max(table, pair.depth)
                elif {a, b} & {self._blade} and ({a, b} - {self._blade}) <= self._links:
                    link = max(link, pair.depth)
        return float(table), float(link)
