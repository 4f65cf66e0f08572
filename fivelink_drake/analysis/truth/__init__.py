"""Simulation, the ground truth the chain is checked against: Monte Carlo lives on the
compiled step map (`montecarlo`), the chain against simulation case by case (`validation`), the
safe sets walked under an adversary (`safety_check`), paired-simulation elasticities
(`sensitivity`) and the fidelity study of the paper's claims (`fidelity`)."""
