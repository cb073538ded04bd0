"""Rule summarize_he_experiment3: He 2022 Tables 5, A2 and 6, Fig 9, and IR maps per parameter (Figs 10, A5-A9)."""

from pathlib import Path

from uastpr import figures_risk as fr
from uastpr.compare import he_experiment3, he_experiment3_comparison, he_table6
from uastpr.io import atomic_path, read_json, read_raster, script_logging

log = script_logging(snakemake)  # noqa: F821
i, o, p = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
label = p.scenario["label"]
keys = [(param, float(v)) for param, values in p.he["sensitivity"].items() for v in values]
inds = {k: read_json(f) for k, f in zip(keys, i.indicators)}
table = he_experiment3(inds, label)
names = [u["name"] for u in p.ua_types]
t6 = he_table6(p.ua_types[names.index(p.he["ua_type"])], p.model["air_density_kgm3"], p.shear_exponent,
               p.model["gravity_ms2"])
for df, out in ((table, o.table), (t6, o.table6), (he_experiment3_comparison(table, label), o.comparison)):
    with atomic_path(out) as tmp:
        df.to_csv(tmp, index=False)
log.info("\n%s\n%s", table.to_string(index=False), t6.to_string(index=False))
ir_file = dict(zip(keys, i.irs))
grid = read_raster(i.irs[0])[1]
lam = [k for k in keys if k[0] == "failure_rate_per_h"]
lam_table = table[table["parameter"] == "failure_rate_per_h"].rename(columns={"value": "packages_per_person_per_year"})
fr.volume_sweep(lam_table, {k[1]: read_raster(ir_file[k])[0] for k in lam}, o.fig9a, o.fig9b, label=label,
                xlabel="failure rate λ (per flight hour)", title_what="failure rate", loglog=True)
maps = Path(o.maps)
maps.mkdir(parents=True, exist_ok=True)
figure_of = {"cd_mean": "fig10", "failure_rate_per_h": "figA5", "frontal_area_m2": "figA6",
             "wind_speed_factor": "figA7", "fatality_a_j": "figA8", "fatality_b": "figA9"}
for param, values in p.he["sensitivity"].items():  # one parameter's grids in memory at a time
    fr.ir_maps_by_variant({f"{param} = {v:g}": read_raster(ir_file[(param, float(v))])[0] for v in values}, grid,
                          maps / f"{figure_of[param]}_ir_by_{param}.png", label=label,
                          title=f"Annual IR per {param} (He {figure_of[param].replace('fig', 'Fig ')})",
                          hub_xy=p.scenario["hub_xy"])
