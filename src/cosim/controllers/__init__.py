"""Controllers that compute the UGV accelerations (the baseline law; the MPCs)."""
