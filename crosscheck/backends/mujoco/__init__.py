"""The ``mujoco`` backend: the MuJoCo model, its step loop, the backend."""
