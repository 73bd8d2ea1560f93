"""Analysis of displacement fields: angular mode decomposition (Head, Levine & MacKintosh 2005)."""
