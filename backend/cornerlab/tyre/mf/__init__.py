"""The Magic Formula evaluation, one module per section as in MFeval.

`coefficients` (version, use mode, coefficient extraction), `inputs` (limit checks, dfz, dpi,
alpha*, gamma*, pressure factors), `pure_slip` (Fx0, Fy0), `combined_slip` (G_xalpha,
G_ykappa, S_Vykappa), `moments` (My, Mx, Mz) and `shape` (the sine and cosine shape functions
and their partials). `cornerlab.tyre.magic_formula` runs them in that order.
"""
