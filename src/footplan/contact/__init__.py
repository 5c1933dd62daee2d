"""Where the foot forces are computed (:mod:`footplan.contact.forces`, applied along a motion by
:mod:`footplan.contact.loads`), and the physical checks of a plan, one rule per module: friction
cones, leg lengths, CoM clearance above the terrain."""
