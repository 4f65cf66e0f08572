"""Questions answered on a built mesh's chain: the loaded `Mesh` and its `Question` objects
(`question`: eq. 15, exact solves, residual lives), the controller-choice policies (`policies`),
the bounded-noise safe sets (`safety`) and the mean life against the mean slope (`sweeps`,
Fig. 9's data). Imports `mesh` and `chain`; no simulation except the nominal state's settling."""
