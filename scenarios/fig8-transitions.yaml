# Fig. 8: within 12 s, one after another: omega down, h_a set, A_2 up, b set, dphi_12 down.
# A_1 = 8 deg, A_3 = 15 deg, dphi_12 = pi/2 at the start (the paper's caption).
name: fig8-transitions
stop_time: 12.0
components:
  cpg:
    fmu: NACPG
    start: {omega: 1 Hz, A_1: 8 deg, A_2: 10 deg, A_3: 15 deg, A_4: 10 deg,
            dphi_1: 90 deg, dphi_2: 30 deg, dphi_3: 30 deg}
events:
  - {at: 2.0, set: {cpg.omega: 0.6 Hz}}
  - {at: 4.0, set: {cpg.h_a_1: 0.3, cpg.h_a_2: 0.3, cpg.h_a_3: 0.3, cpg.h_a_4: 0.3}}
  - {at: 5.5, set: {cpg.A_2: 20 deg}}
  - {at: 7.0, set: {cpg.b_1: 0.3, cpg.b_2: 0.3, cpg.b_3: 0.3, cpg.b_4: 0.3}}
  - {at: 8.5, set: {cpg.dphi_1: 45 deg}}
