# SWIFT without interaction reasoning (IR): the direct channel M_p only, no co-influenced or co-influencing one.
# swift-pyg train --config sim --config swift_pairwise --out runs/pairwise
model:
  name: swift
  config: {ablations: {pairwise: true}}
