"""What momtsp reproduce builds: the artefacts (what to run), their plans and estimates, scores, tables and figures."""
