# toon: cel shading after Lake et al. (NPAR 2000). max(L.n, 0) under a headlight indexes the
# lecture's 2-texel shadow/lit texture (boundary at L.n = 0.5); black outlines on top.
name: toon
description: Two-tone cel shading (shadow / lit) with a headlight, black outlines.
fills:
  - type: toon
    material: "#e0a060"
    ambient: 0.55
    diffuse: 0.45
    lookup: nearest
line_sets:
  - name: outline
    color: black
    thickness: 2.0
