"""The FMU slaves' sources, installed as package data: harness.fmus.build stages one script
and mrise_slave_base into each FMU (they are never imported from here by the host)."""
