# Two soleus muscles in one node (left and right leg), stepped together.
# Use: myolattice node --muscles config/legs.muscles.yaml
# Topics: soleus_l/..., soleus_r/...; shared: joint_states, /diagnostics, ~/reset.
format: myolattice-muscles
version: 1
threads: 0                    # 0 = min(cores, muscles)
muscles:
  - name: soleus_l
    model: bundled:soleus
    mechanics: soleus_ankle_l.yaml
  - name: soleus_r
    model: bundled:soleus
    mechanics: soleus_ankle.yaml
