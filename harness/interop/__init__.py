"""Other FMI hosts and formats: SSP export, libcosim and ecos runs of the same system."""
