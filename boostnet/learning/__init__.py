"""Learning: the network format (``network``), mapminmax scaling (``scaling``), the trainbr and MLP
estimators (``trainbr``, ``mlp``), the search/fit fan-out (``search``) and DAgger (``dagger``).

Nothing is re-exported here: importing a submodule (``boostnet.network``, the torch-free
format and numpy forward pass the ANN controller uses) must not import torch or scikit-learn.
Import from the submodule itself, e.g. ``from boostnet.learning.trainbr import BRNetwork``.
"""
