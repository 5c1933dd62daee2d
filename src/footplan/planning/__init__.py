"""The planner's decisions, as a pipeline of stages (:mod:`footplan.planning.pipeline`): phase
curves and where they cross (the step transition, :mod:`footplan.planning.transition`), dual
support, lateral placement, footholds on the terrain, the contact schedule, swing feet."""
