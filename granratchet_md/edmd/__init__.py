"""EDMD engine: exact event-driven dynamics of hard disks and a polygonal object."""
