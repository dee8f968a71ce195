"""Training and evaluation data: procedural shapes, partial views, records.

- :mod:`scarp.data.shapes`: mesh generators of the nine categories.
- :mod:`scarp.data.views`: ray-cast partial views in random poses.
- :mod:`scarp.data.records`: the sharded ``.npz`` dataset format.
- :mod:`scarp.data.synth`: building whole datasets.
"""
