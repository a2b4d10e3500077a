# (filled in by the drivers work)
