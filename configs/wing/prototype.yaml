# The paper's prototype section (Fig. 1), redrawn: chord 591 mm, maximum thickness 71 mm at
# 30 % of the chord (NACA 0012 ordinates), nodes 1, 2, 5 and 6 fixed to the spar, active
# struts B, L, M, N and O with Table I's Category I models.
#
# ILLUSTRATIVE NUMBERS. The paper gives neither the drawing's coordinates nor any stiffness or
# force gain. The nodes sit on the NACA 0012 contour at the stations below; the member and
# skin stiffnesses and the force gains are round values (stiff chords, compliant posts and
# diagonals, soft skin) chosen so that the truss loads a strut with 10-40 N/mm against 20 N/V
# (240 N at 12 V), and the posts shared by neighbouring bays couple their struts. They were
# never fitted to Table IV or to the Category II models (which the coupled plant does not
# reproduce, and need not).
#
# Layout: a leading-edge bay (nodes 3, 4 and the nose 14) ahead of the spar, driven by B; three
# X-braced bays aft of it (5-6-7-8, 7-8-9-10, 9-10-11-12), each with one active diagonal (L,
# M, N) and a compliant passive one; the trailing-edge triangle (11, 12, 13), whose lower edge
# O is active, braced to node 10. Sliding skin sheets are springs along both surfaces.
schema_version: 1
kind: wing
name: prototype
description: ATBMW prototype rib section (illustrative stiffnesses and force gains; see the comments)
nodes:
  '1': [177, 35.5]
  '2': [177, -35.5]
  '3': [70, 29.4]
  '4': [70, -29.4]
  '5': [250, 33.7]
  '6': [250, -33.7]
  '7': [340, 28.1]
  '8': [340, -28.1]
  '9': [430, 19.8]
  '10': [430, -19.8]
  '11': [510, 10.8]
  '12': [510, -10.8]
  '13': [591, 0]
  '14': [0, 0]
fixed: [1, 2, 5, 6]
members:
  # leading-edge bay and nose
  - {name: u31, nodes: [3, 1], stiffness: 400}
  - {name: l42, nodes: [4, 2], stiffness: 400}
  - {name: v34, nodes: [3, 4], stiffness: 10}
  - {name: d32, nodes: [3, 2], stiffness: 40}
  - {name: n143, nodes: [14, 3], stiffness: 400}
  - {name: n144, nodes: [14, 4], stiffness: 400}
  - {name: B, nodes: [4, 1], actuator: ../../datasets/paper/models/B_catI.yaml, force_gain: 20, u_limits: [-12, 12]}
  # bay 5-6-7-8
  - {name: u57, nodes: [5, 7], stiffness: 400}
  - {name: l68, nodes: [6, 8], stiffness: 400}
  - {name: v78, nodes: [7, 8], stiffness: 10}
  - {name: d58, nodes: [5, 8], stiffness: 40}
  - {name: L, nodes: [6, 7], actuator: ../../datasets/paper/models/L_catI.yaml, force_gain: 20, u_limits: [-12, 12]}
  # bay 7-8-9-10
  - {name: u79, nodes: [7, 9], stiffness: 400}
  - {name: l810, nodes: [8, 10], stiffness: 400}
  - {name: v910, nodes: [9, 10], stiffness: 10}
  - {name: d710, nodes: [7, 10], stiffness: 40}
  - {name: M, nodes: [8, 9], actuator: ../../datasets/paper/models/M_catI.yaml, force_gain: 20, u_limits: [-12, 12]}
  # bay 9-10-11-12
  - {name: u911, nodes: [9, 11], stiffness: 400}
  - {name: l1012, nodes: [10, 12], stiffness: 400}
  - {name: v1112, nodes: [11, 12], stiffness: 10}
  - {name: d912, nodes: [9, 12], stiffness: 40}
  - {name: N, nodes: [10, 11], actuator: ../../datasets/paper/models/N_catI.yaml, force_gain: 20, u_limits: [-12, 12]}
  # trailing-edge triangle
  - {name: u1113, nodes: [11, 13], stiffness: 400}
  - {name: d1013, nodes: [10, 13], stiffness: 40}
  - {name: O, nodes: [12, 13], actuator: ../../datasets/paper/models/O_catI.yaml, force_gain: 20, u_limits: [-12, 12]}
skin:
  - {nodes: [14, 3, 1, 5, 7, 9, 11, 13], stiffness: 2}
  - {nodes: [14, 4, 2, 6, 8, 10, 12, 13], stiffness: 2}
