"""The behavior tree's leaves and subtrees (py_trees): perceive, select, plan, execute, verify, place,
push, retract. Leaves are thin clients of ``perception``, ``planning`` and ``robot`` and never block in
``update()``; retries and fallbacks live in the tree.
"""
