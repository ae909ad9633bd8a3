"""singmap's numerics: mechanism model, branch-and-prune paver, singularity classification."""
