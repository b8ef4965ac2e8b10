# myolattice mechanics configuration: every physical parameter, SI units.
# All fields are optional; omitted ones take these defaults. Load with
#   myolattice simulate --config config/mechanics.yaml ...
dt: 0.001                     # time step (s)
density: 1060.0               # muscle density (kg/m^3); masses are lumped per spatial point
gravity: [0.0, 0.0, 0.0]      # gravity (m/s^2) in the model frame; zero = off
specific_tension: 300000.0    # specific tension (Pa): F_max of a fibre = this x its PCSA share (V_f / L_opt)
                              # 0.3 MPa: the value finite-element muscle models commonly use, inside the in-vivo range of
                              # human muscle: soleus 0.15 MPa (Maganaris et al. 2001, J Appl Physiol 90:865), knee extensors
                              # 0.25 MPa (Narici et al. 1992, Eur J Appl Physiol 65:438). OpenSim gait models are scaled higher
                              # (Rajagopal et al. 2016: 0.6 MPa) to reach gait joint moments; raise it to compare with them
max_contraction_velocity: 10.0  # v_max in optimal fibre lengths per second
fibre_damping: 0.01           # OpenSim fiber_damping: damping force F_max * beta * v/(v_max L_opt)
mass_damping: 20.0            # mass-proportional damping rate (1/s)
activation:                   # De Groote first-order activation dynamics
  tau_activation: 0.015       # (s)
  tau_deactivation: 0.060     # (s)
  smoothing_b: 0.1            # steepness of the activation/deactivation switch (OpenSim's code value)
  min_activation: 0.01        # floor of activation (as OpenSim's Millard muscle; DeGroote's has none)
  max_substep: 0.001          # largest RK4 sub-step of the activation ODE (s)
tissue:                       # passive matrix between the fibres, integrated per lattice-cell corner
  shear_modulus: 5000.0       # neo-Hookean shear modulus mu (Pa), isochoric: relaxed muscle is a few kPa
                              # (shear-wave elastography; issue 17's FE reference used 2-10 kPa; Blemker et al. 2005, J Biomech 38:657)
  bulk_modulus: 10000000.0    # local bulk modulus (Pa) of every lattice cell: K/mu = 2000, nearly incompressible; 0 = off
  youngs_modulus: 0.0         # legacy link network (Pa); 0 = none. Links carry load along the fibres into the origin
  damping_time: 0.005         # (s): link damping c = k * this (legacy links only)
volume:                       # volume preservation F = -k (V - V0) grad V, k = bulk_modulus / V0 (Eq. 5)
  enabled: true
  bulk_modulus: 1.0e9         # (Pa), about water's 2.2e9 Pa
aponeurosis:                  # elastic sheets on the model's aponeurosis faces (the free part of the origin face too)
  enabled: true
  youngs_modulus: 7.88e8      # in-plane modulus (Pa): human Achilles tendon 788 +- 181 MPa (Magnusson et al. 2003, Acta Physiol Scand 177:185)
  thickness: 0.001            # (m) calibrated: the soleus's aponeuroses then stretch ~1 % at MVC, the stiff end of the
                              # in-vivo range (1.4 % at 2.6 kN, Magnusson et al. 2003; 5.9 % at MVC, Muramatsu et al. 2001)
  damping_time: 0.002         # (s)
origin:                       # the origin face's bone attachment: the (v, w) patch of it held fixed
  v: [0.0, 1.0]
  w: [0.0, 0.3333333333333333] # proximal third: the soleus arises from the upper fibula and the soleal line of the tibia
                              # (Gray's Anatomy); use [0.0, 1.0] for a whole rigid origin face
  sliding: false              # true = the patch holds only along the line of action and slides in the face plane
                              # (the Hill limit case's end plate, used by `validate`'s parallel block); false = bonded
insertion:                    # boundary condition at the insertion's tendon edge
  mode: isometric             # isometric | prescribed | tendon
  tendon_edge: W1             # edge of the insertion face where the tendon leaves (W1 = distal for the bundled soleus);
                              # the insertion face itself (U1) = the whole face pulls (a parallel-fibred muscle)
  tendon_stiffness: 200000.0  # (N/m), tendon mode; the tendon pulls but never pushes (slack when shortened)
  sliding: false              # true = the insertion is held/pulled only along the line of action, free across it
  fixed_faces: []             # faces held fixed with the origin face (e.g. [W0] to pin a proximal end to bone)
  trajectory: []              # [[time s, muscle-tendon length change m], ...], linear; prescribed and tendon modes
groups: []                    # excitation groups by (v, w) ranges; empty = one group named after the region
# groups:
#   - {name: medial, v: [0.0, 0.5], w: [0.0, 1.0]}
#   - {name: lateral, v: [0.5, 1.0], w: [0.0, 1.0]}
integrator:                   # the linearly implicit step (docs/integrator-limits.md)
  tangent: bound              # bound = one constant scalar band bounding every stiffness isotropically (cheapest);
                              # exact_cells = 3n x 3n sparse step matrix with the cells' exact Gauss-Newton bulk tangent,
                              # refactorised when a cell corner's gradient turns: closes the 1 ms force-velocity (-0.25 v_max)
                              # and dt-convergence gaps, but costs 1.8x the bound step (2.2x legacy, above issue 17's 1.5x)
                              # and the passive release's energy can rise (+3.6 % at one step), so not the default
joints: []                    # joints crossed (moment-arm model, docs/kinematics.md); empty = none, at most 8
# joints:
#   - name: ankle_angle_r     # matched against sensor_msgs/JointState.name
#     moment_arm: [0.05]      # r(theta) = c0 + c1 theta + ... (m, theta in rad); r = -dL/dtheta
#     reference_angle: 0.0    # (rad) pose at which the muscle-tendon length is the rest length
#     valid_range: [-0.6, 0.4] # (rad) optional: angles over which the moment-arm polynomial holds;
#                             # the node rejects joint angles outside it (and outside kinematics.min/max_angle)
