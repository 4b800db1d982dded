"""FMUs from the slaves: the build, the modelDescription patch, the on-demand cache."""
