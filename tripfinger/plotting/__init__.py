"""Figures and animation: how figures are written, the paper's Figs. 5-7, the certificate
and contact-mode plots."""
