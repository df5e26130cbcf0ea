//! Assistance: the planner p_T = f̂(ξ_T − P_G*) and the blend u* = (1 − α)u_T + α p_T (paper eq. 11, 12).
