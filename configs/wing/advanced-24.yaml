# A longer rib section with 24 active struts: the advanced wing the paper's Remark 5 means,
# whose coupled dynamics at each actuator no one could identify. Chord 1200 mm (NACA 0012
# ordinates), the spar at 25 % of the chord (nodes U0 and L0 fixed), twelve X-braced bays aft
# of it; in each bay the rising diagonal (D1..D12) and the lower chord (C1..C12) are active,
# the falling diagonal, the upper chord and the post passive; the trailing-edge triangle and
# the skin close it. Every strut has the same lead-screw actuator (relative degree 2, so masses
# may be added). ILLUSTRATIVE NUMBERS, as in prototype.yaml: nothing here is identified.
schema_version: 1
kind: wing
name: advanced-24
description: 24-strut rib section (illustrative geometry, stiffnesses and force gains)
nodes:
  U0: [300, 71.3]
  L0: [300, -71.3]
  U1: [367.5, 72]
  L1: [367.5, -72]
  U2: [435, 71]
  L2: [435, -71]
  U3: [502.5, 68.7]
  L3: [502.5, -68.7]
  U4: [570, 65.3]
  L4: [570, -65.3]
  U5: [637.5, 60.9]
  L5: [637.5, -60.9]
  U6: [705, 55.8]
  L6: [705, -55.8]
  U7: [772.5, 50]
  L7: [772.5, -50]
  U8: [840, 43.6]
  L8: [840, -43.6]
  U9: [907.5, 36.6]
  L9: [907.5, -36.6]
  U10: [975, 29.1]
  L10: [975, -29.1]
  U11: [1042.5, 21.1]
  L11: [1042.5, -21.1]
  U12: [1110, 12.5]
  L12: [1110, -12.5]
  TE: [1200, 0]
fixed: [U0, L0]
members:
  - {name: u1, nodes: [U0, U1], stiffness: 400}
  - {name: v1, nodes: [U1, L1], stiffness: 10}
  - {name: f1, nodes: [U0, L1], stiffness: 40}
  - {name: D1, nodes: [L0, U1], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C1, nodes: [L0, L1], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u2, nodes: [U1, U2], stiffness: 400}
  - {name: v2, nodes: [U2, L2], stiffness: 10}
  - {name: f2, nodes: [U1, L2], stiffness: 40}
  - {name: D2, nodes: [L1, U2], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C2, nodes: [L1, L2], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u3, nodes: [U2, U3], stiffness: 400}
  - {name: v3, nodes: [U3, L3], stiffness: 10}
  - {name: f3, nodes: [U2, L3], stiffness: 40}
  - {name: D3, nodes: [L2, U3], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C3, nodes: [L2, L3], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u4, nodes: [U3, U4], stiffness: 400}
  - {name: v4, nodes: [U4, L4], stiffness: 10}
  - {name: f4, nodes: [U3, L4], stiffness: 40}
  - {name: D4, nodes: [L3, U4], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C4, nodes: [L3, L4], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u5, nodes: [U4, U5], stiffness: 400}
  - {name: v5, nodes: [U5, L5], stiffness: 10}
  - {name: f5, nodes: [U4, L5], stiffness: 40}
  - {name: D5, nodes: [L4, U5], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C5, nodes: [L4, L5], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u6, nodes: [U5, U6], stiffness: 400}
  - {name: v6, nodes: [U6, L6], stiffness: 10}
  - {name: f6, nodes: [U5, L6], stiffness: 40}
  - {name: D6, nodes: [L5, U6], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C6, nodes: [L5, L6], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u7, nodes: [U6, U7], stiffness: 400}
  - {name: v7, nodes: [U7, L7], stiffness: 10}
  - {name: f7, nodes: [U6, L7], stiffness: 40}
  - {name: D7, nodes: [L6, U7], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C7, nodes: [L6, L7], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u8, nodes: [U7, U8], stiffness: 400}
  - {name: v8, nodes: [U8, L8], stiffness: 10}
  - {name: f8, nodes: [U7, L8], stiffness: 40}
  - {name: D8, nodes: [L7, U8], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C8, nodes: [L7, L8], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u9, nodes: [U8, U9], stiffness: 400}
  - {name: v9, nodes: [U9, L9], stiffness: 10}
  - {name: f9, nodes: [U8, L9], stiffness: 40}
  - {name: D9, nodes: [L8, U9], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C9, nodes: [L8, L9], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u10, nodes: [U9, U10], stiffness: 400}
  - {name: v10, nodes: [U10, L10], stiffness: 10}
  - {name: f10, nodes: [U9, L10], stiffness: 40}
  - {name: D10, nodes: [L9, U10], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C10, nodes: [L9, L10], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u11, nodes: [U10, U11], stiffness: 400}
  - {name: v11, nodes: [U11, L11], stiffness: 10}
  - {name: f11, nodes: [U10, L11], stiffness: 40}
  - {name: D11, nodes: [L10, U11], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C11, nodes: [L10, L11], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: u12, nodes: [U11, U12], stiffness: 400}
  - {name: v12, nodes: [U12, L12], stiffness: 10}
  - {name: f12, nodes: [U11, L12], stiffness: 40}
  - {name: D12, nodes: [L11, U12], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: C12, nodes: [L11, L12], actuator: lead_screw.yaml, force_gain: 20, u_limits: [-12, 12]}
  - {name: te_u, nodes: [U12, TE], stiffness: 400}
  - {name: te_l, nodes: [L12, TE], stiffness: 400}
skin:
  - {nodes: [U0, U1, U2, U3, U4, U5, U6, U7, U8, U9, U10, U11, U12, TE], stiffness: 2}
  - {nodes: [L0, L1, L2, L3, L4, L5, L6, L7, L8, L9, L10, L11, L12, TE], stiffness: 2}
