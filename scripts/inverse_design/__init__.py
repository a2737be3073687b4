"""The inverse-design examples of docs/inverse-design.md and docs/photopolymerization.md
as one package: surrogates trained on morphgen datasets, inverted for targets, every
proposal verified by running morphgen again.

Run a module with scripts/ on the import path, e.g.
`PYTHONPATH=scripts python -m inverse_design.train --dataset … --out …` (the *_run.sh
drivers set it). Shared pieces:

- `campaign`: the one reader of a dataset's campaign.toml, the unit table, and the TOML
  writer of the scene configs and campaigns handed back to morphgen;
- `runner`: the one function that runs `morphgen run` / `morphgen generate` on a config
  text and reads back its summary or rows;
- `plot`: the pictures (matplotlib);
- `hinge`, `voxel`: the design spaces and surrogates of the hinge and voxel examples.
"""
