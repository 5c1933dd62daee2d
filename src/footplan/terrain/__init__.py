"""Terrain: a base plane, features on it (blocks, ramps, grids — each one module implementing
:class:`~footplan.terrain.feature.TerrainFeature`) and a lateral slope. To add a terrain
feature, add a module here that implements the Protocol."""

from footplan.terrain.block import Block
from footplan.terrain.feature import FeatureSurface, TerrainFeature
from footplan.terrain.grid import HeightGrid
from footplan.terrain.ramp import Ramp
from footplan.terrain.terrain import Terrain, TerrainSample, terrain_of

__all__ = [
    "Block",
    "FeatureSurface",
    "HeightGrid",
    "Ramp",
    "Terrain",
    "TerrainFeature",
    "TerrainSample",
    "terrain_of",
]
