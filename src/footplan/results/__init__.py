"""What a plan is: the result records (:mod:`footplan.results.records`), the sampled trajectory,
and how a plan's motion is sampled."""
