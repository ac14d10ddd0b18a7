# One rule per row of guardrl.figures.FIGURES (rule fig_<name>): the tables it draws in, the PDF
# and PNG out, drawn by its plot module. A figure is its plot module and its row; nothing here
# names one. The default scale's figures go to figures/, another's to figures/<scale>/.
for fig in FIGURE_ROWS:
    for name in figure_names(fig):
        job(figure_rule_name(name),
            input=figure_inputs(fig),
            output={"pdf": figure(name),
                    "png": report(figure(name, "png"), caption="../report/figure.rst", category=fig.category)},
            each=f"figures/{name}",
            params={"name": name, "caption": fig.caption, "scale": SCALE,
                    "cfg": decided(BASE, fig.sections) if fig.sections else {}},
            mem_mb=None, runtime=None, script_name="figure")
