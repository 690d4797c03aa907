//! The flexible membrane: bonded-ball lattice, pressure, volume.
