"""Graded gmsh meshes of the layer, refined geometrically toward the contact line."""
