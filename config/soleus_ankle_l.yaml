# Mechanics of the bundled soleus driving an ankle (docs/kinematics.md).
# Everything not named here keeps the defaults of config/mechanics.yaml.
# Use: myolattice node --config config/soleus_ankle.yaml
insertion:
  mode: tendon                # the tendon spring carries the load; its far end follows the joint
  tendon_stiffness: 200000.0  # (N/m)
joints:
  - name: ankle_angle_l       # positive = plantarflexion (the soleus shortens)
    moment_arm: [0.05]        # (m) constant; e.g. [0.05, -0.01] for r = 0.05 - 0.01 theta
    reference_angle: 0.0      # (rad) the model's rest length is its length at this angle
