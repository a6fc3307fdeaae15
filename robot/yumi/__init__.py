"""The ABB YuMi IRB 14000: our description (``yumi.yaml`` + ``description.py``) and its MJCF emitter.

``build_description(tools=...)`` gives the links, joints, collision primitives, inertias and tool
frames; ``to_urdf`` emits URDF for Pinocchio and PlaCo, and ``mjcf.add_robot`` the same robot into a
MuJoCo ``MjSpec``. Credits and sources are in ``README.md`` beside this file.
"""
