"""The plant's parameters by the names users type (--param, sweeps, identification): where each
lives in the dynamics core and the step that exposes it. Plain data, so the CLI's parser reads
them without loading the dynamics."""

# name -> (PlantParams body attribute, index): the drag coefficients by the paper's names.
PARAM_PATHS = {"kx": ("drag_force", 0), "ky": ("drag_force", 1), "kz": ("drag_force", 2),
               "cx": ("drag_moment", 0), "cy": ("drag_moment", 1), "cz": ("drag_moment", 2),
               "ixx": ("inertia", 0), "iyy": ("inertia", 1), "izz": ("inertia", 2),
               "mass": ("mass", None)}
ROTOR_PARAMS = ("tau", "kt")            # the same on all four rotors
PARAMS = (*PARAM_PATHS, *ROTOR_PARAMS)  # everything identification can fit

# The paper pairs each drag coefficient with the step that exposes it (Tables 2-5); inertias and
# mass follow the same axes.
PARAM_AXIS = {"kx": "x", "ky": "y", "kz": "z", "cx": "roll", "cy": "pitch", "cz": "yaw",
              "ixx": "roll", "iyy": "pitch", "izz": "yaw", "mass": "z"}
