"""The generic stochastic generator: trial tows, topological corrections, corrected specimen.

Modules (the pipeline's steps, Fig. 10 of Rinaldi et al. 2012):

- :mod:`.grid`: the common cell-centred x-y grid (Eq. 5);
- :mod:`.trial`: trial sections, systematic profiles + Markov-chain deviations, cross-correlation;
- :mod:`.discretize`: ellipses -> sparse z-interval records, area-conserving (Appendix A);
- :mod:`.edge_retreat`: rho-ordering by edge retreat + area-restoring dilation (3.3(b), 3.4(a));
- :mod:`.cycles`: breaks rare O^(z) cycles among tows cohabiting a point (before z-ordering);
- :mod:`.zorder`: z-ordering at multiply occupied points (3.3(c), 3.4(b)), vectorised;
- :mod:`.smoothing`: constrained along-fibre smoothing of the corrections (3.4(c));
- :mod:`.torus`: the torus of a periodic-deviation specimen (whole wrapped sections, neighbours
  modulo the grid) for steps 2-5;
- :mod:`.verify`: interpenetration / ordering checks;
- :mod:`.pipeline`: :func:`generate`, the sequence of the steps above.
"""

from textile_dsl.generator.pipeline import PROCEDURES, STAGES, check_procedure, generate

__all__ = ["generate", "check_procedure", "PROCEDURES", "STAGES"]
