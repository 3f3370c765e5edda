"""Result tables from run directories (``scape-report``; the plots are ``scape-plot``'s)."""
